"""The Foxglove layout of the live view: per joint, reference and position, error, effort;
``/diagnostics`` beside them.

Written in the layout JSON the Foxglove app imports (Layouts → Import from file):
``configById`` holds each panel's configuration under ``Type!id``, ``layout`` the mosaic tree
(``first``/``second``/``direction``/``splitPercentage``) of those ids. The plots read the named
law-state channel (``/tdc_controller/law_state``) of :mod:`tdc_control.view.channels`, which
an older controller's layout ``~/controller_state`` feeds as well, the diagnostics panel
the forwarded ``/diagnostics``. ``config/foxglove/tdc.json`` is :func:`layout` for the
one-joint configs; ``tdc view --layout FILE --joints …`` writes it for other joints.
"""

from __future__ import annotations

import json
import re
from collections.abc import Iterator, Sequence
from typing import Any

from tdc_control.params import ConfigError
from tdc_control.view.channels import STATE_TOPIC

DIAGNOSTICS_TOPIC = '/diagnostics'
COMMANDS_TOPIC = '/effort_commands'
# (panel id suffix, title, [(field, label)]) of the plots drawn for each joint.
JOINT_PLOTS = (
    ('tracking', 'reference and position [rad]', (('reference', 'θ_d'), ('position', 'θ'))),
    ('error', 'error [rad]', (('error', 'e = θ_d − θ'),)),
    ('effort', 'effort', (('effort', 'τ (saturated)'), ('effort_unsaturated', 'τ unsaturated'),
                          ('time_delay_estimate', 'time-delay estimate'))),
)
_SAFE = re.compile(r'[^A-Za-z0-9_]')


def state_path(joint: str, field: str) -> str:
    """The message path of one field of one joint on the named state channel."""
    return f'{STATE_TOPIC}.joints.{joint}.{field}'


def _plot(title: str, series: Sequence[tuple[str, str]]) -> dict[str, Any]:
    return {'foxglovePanelTitle': title,
            'paths': [{'value': path, 'enabled': True, 'timestampMethod': 'receiveTime',
                       'label': label} for path, label in series],
            'showXAxisLabels': True, 'showYAxisLabels': True, 'showLegend': True,
            'legendDisplay': 'floating', 'showPlotValuesInLegend': True, 'isSynced': True,
            'xAxisVal': 'timestamp', 'followingViewWidth': 10, 'sidebarDimension': 240}


def _split(nodes: Sequence[Any], direction: str) -> Any:
    """A mosaic tree that gives each node an equal share along ``direction``."""
    if len(nodes) == 1:
        return nodes[0]
    half = len(nodes) // 2
    return {'first': _split(nodes[:half], direction), 'second': _split(nodes[half:], direction),
            'direction': direction, 'splitPercentage': 100.0 * half / len(nodes)}


def layout(joints: Sequence[str]) -> dict[str, Any]:
    """The live view's layout for these joints (one column of three plots per joint)."""
    if not joints:
        raise ConfigError('layout: joints: no joint names given (expected at least one)')
    panels: dict[str, Any] = {}
    columns = []
    for joint in joints:
        ids = []
        for suffix, title, series in JOINT_PLOTS:
            panel = f'Plot!{_SAFE.sub("_", joint)}_{suffix}'
            if panel in panels:
                raise ConfigError(f'layout: joints: {joint!r} gives the panel id {panel!r} '
                                  'twice (joint names must differ in letters or digits)')
            panels[panel] = _plot(f'{joint}: {title}',
                                  [(state_path(joint, field), label) for field, label in series])
            ids.append(panel)
        columns.append(_split(ids, 'column'))
    panels['DiagnosticSummary!tdc'] = {'topicToRender': DIAGNOSTICS_TOPIC, 'pinnedIds': [],
                                       'minLevel': 0, 'hardwareIdFilter': '',
                                       'sortByLevel': True}
    panels['RawMessages!commands'] = {'topicPath': COMMANDS_TOPIC, 'diffEnabled': False,
                                      'diffMethod': 'custom', 'diffTopicPath': '',
                                      'showFullMessageForDiff': False, 'expansion': 'all'}
    side = _split(['DiagnosticSummary!tdc', 'RawMessages!commands'], 'column')
    tree = {'first': _split(columns, 'row'), 'second': side, 'direction': 'row',
            'splitPercentage': 100.0 * len(joints) / (len(joints) + 1)}
    return {'configById': panels, 'globalVariables': {}, 'userNodes': {},
            'playbackConfig': {'speed': 1.0}, 'layout': tree}


def dumps(value: dict[str, Any]) -> str:
    """The layout file's text (stable: sorted keys, two-space indent, final newline)."""
    return json.dumps(value, indent=2, sort_keys=True, ensure_ascii=False) + '\n'


def mosaic_panels(tree: Any) -> Iterator[str]:
    """The panel ids a mosaic tree places, left to right."""
    if isinstance(tree, str):
        yield tree
    else:
        yield from mosaic_panels(tree['first'])
        yield from mosaic_panels(tree['second'])


def message_paths(value: dict[str, Any]) -> list[str]:
    """Every message path or topic the layout's panels read."""
    paths: list[str] = []
    for config in value['configById'].values():
        paths += [entry['value'] for entry in config.get('paths', ())]
        paths += [config[key] for key in ('topicToRender', 'topicPath') if config.get(key)]
    return paths


def topic_of(path: str) -> str:
    """``/a/b.c.d`` → ``/a/b`` (a message path's topic; topics hold no dots)."""
    return path.split('.', 1)[0]
