"""Every dependency key of package.xml resolves on a ROS install (``rosdep install``).

A key is either upstream (``rosdep/upstream_keys.yaml``: rosdep keys of ros/rosdistro and
ROS packages released into Jazzy, with the date they were checked) or defined by the
package's own rosdep source ``rosdep/tdc_control.yaml``, which rosdep itself must read and
resolve (the real ``rosdep`` from PyPI, offline: a sources list holding only that file).
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[2]
DEPEND_TAGS = ('depend', 'build_depend', 'buildtool_depend', 'exec_depend', 'test_depend',
               'build_export_depend', 'doc_depend')


def package_keys() -> dict[str, str]:
    """{key: tag} of every dependency package.xml declares."""
    root = ElementTree.parse(REPO / 'package.xml').getroot()
    return {element.text.strip(): element.tag for tag in DEPEND_TAGS
            for element in root.iter(tag) if element.text}


def upstream() -> dict:
    return yaml.safe_load((REPO / 'rosdep' / 'upstream_keys.yaml').read_text())


def own_keys() -> dict:
    return yaml.safe_load((REPO / 'rosdep' / 'tdc_control.yaml').read_text())


def requirement_names() -> set[str]:
    names = set()
    for line in (REPO / 'requirements.txt').read_text().splitlines():
        line = line.split('#', 1)[0].strip()
        if line:
            names.add(re.split(r'[\[=<>!~ ]', line, maxsplit=1)[0].lower())
    return names


def test_every_package_xml_key_is_upstream_or_in_the_package_rosdep_file() -> None:
    listed = upstream()
    assert re.fullmatch(r'\d{4}-\d{2}-\d{2}', str(listed['checked']))
    known = set(listed['rosdep']) | set(listed['ros_packages']) | set(own_keys())
    keys = package_keys()
    assert 'rclpy' in keys and 'python3-numpy' in keys, keys
    unresolved = sorted(set(keys) - known)
    assert not unresolved, (f'package.xml keys neither upstream (rosdep/upstream_keys.yaml) '
                            f'nor in rosdep/tdc_control.yaml: {unresolved}')


def test_own_keys_do_not_shadow_upstream_and_name_pinned_packages() -> None:
    listed = upstream()
    own = own_keys()
    assert not set(own) & (set(listed['rosdep']) | set(listed['ros_packages']))
    assert set(own) <= set(listed['absent']), 'a key of ours must have been looked up upstream'
    pinned = requirement_names()
    for key, rules in own.items():
        for platform, rule in rules.items():
            if isinstance(rule, dict) and 'pip' in rule:
                for name in rule['pip']['packages']:
                    assert name.lower() in pinned, (key, platform, name)
    # each key of ours is used: an unused definition is a stale one
    assert set(own) <= set(package_keys())


def test_rosdep_itself_resolves_the_package_keys_offline(tmp_path: Path) -> None:
    rosdep = str(Path(sys.executable).parent / 'rosdep')
    sources = tmp_path / 'sources.list.d'
    sources.mkdir()
    # the README's one-line setup, with this checkout's file
    (sources / '50-tdc_control.list').write_text(
        f'yaml file://{REPO / "rosdep" / "tdc_control.yaml"}\n')
    # no distributions: rosdep update reads only the yaml source above (no network)
    index = tmp_path / 'index-v4.yaml'
    index.write_text('type: index\nversion: 4\ndistributions: {}\n')
    env = {**os.environ, 'ROSDEP_SOURCE_PATH': str(sources), 'ROS_HOME': str(tmp_path / 'home'),
           'ROSDISTRO_INDEX_URL': index.as_uri(), 'ROS_PYTHON_VERSION': '3'}
    update = subprocess.run([rosdep, 'update'], env=env, capture_output=True, text=True,
                            timeout=120)
    assert update.returncode == 0, update.stdout + update.stderr
    for key, rules in own_keys().items():
        for os_name in ('ubuntu:noble', 'debian:bookworm'):
            resolved = subprocess.run([rosdep, 'resolve', key, f'--os={os_name}'], env=env,
                                      capture_output=True, text=True, timeout=60)
            assert resolved.returncode == 0, (key, os_name, resolved.stderr)
            rule = rules[os_name.split(':')[0]]
            expected = rule['pip']['packages'] if isinstance(rule, dict) else rule
            lines = resolved.stdout.split()
            assert lines[0] == ('#pip' if isinstance(rule, dict) else '#apt'), lines
            assert lines[1:] == expected, (key, os_name, lines)
