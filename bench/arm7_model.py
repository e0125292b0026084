"""A 7-joint Panda-class MuJoCo arm for the benchmarks: config/models/arm6.xml with a 7th
(flange roll) joint before the payload, no meshes (dynamics from each body's <inertial>)."""

from __future__ import annotations

from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
ARM6 = ROOT / 'config' / 'models' / 'arm6.xml'
JOINTS = [f'joint{i}' for i in range(1, 8)]
SEVENTH = """<body name="link7" pos="0.06 0 0">
                  <joint name="joint7" axis="0 1 0" range="-2.0 2.0"
                         armature="0.02" damping="0.2" frictionloss="0.2"/>
                  <inertial pos="0.01 0 0" mass="0.2" diaginertia="0.0001 0.0001 0.0001"/>
                  <body name="payload" pos="0.04 0 0">"""


def write_arm7(directory: Path) -> Path:
    """The 7-joint model file in ``directory``."""
    text = ARM6.read_text(encoding='utf-8')
    text = text.replace('<body name="payload" pos="0.06 0 0">', SEVENTH, 1)
    text = text.replace('</body>\n              </body>', '</body>\n                </body>\n'
                        '              </body>', 1)
    text = text.replace('<motor name="joint6" joint="joint6" gear="1"/>',
                        '<motor name="joint6" joint="joint6" gear="1"/>\n'
                        '    <motor name="joint7" joint="joint7" gear="1"/>')
    path = directory / 'arm7.xml'
    path.write_text(text, encoding='utf-8')
    return path


def arm7_configs(model: Path) -> tuple[dict, dict]:
    """TDCIM on the 7-joint arm (config/tdcim_arm6.yaml's gains, the 7th joint as the 6th)
    and its plant params, as flat params."""
    controller = {
        'law': 'tdcim', 'joints': JOINTS, 'sample_period': 0.001,
        'm_bar': [0.075, 0.14, 0.055, 0.011, 0.012, 0.0066, 0.005],
        'k_d': [30.0, 30.0, 30.0, 40.0, 40.0, 40.0, 40.0],
        'k_p': [225.0, 225.0, 225.0, 400.0, 400.0, 400.0, 400.0],
        'effort_limit': [150.0, 150.0, 80.0, 30.0, 30.0, 15.0, 15.0],
        'reference.generator': 'eq33',
        'reference.amplitude': [0.5, 0.4, 0.4, 0.6, 0.5, 0.8, 0.5],
        'reference.frequency': [0.2, 0.25, 0.3, 0.4, 0.35, 0.5, 0.45],
        'reference.start_time': 0.0,
        'reference.offset': [0.0, 0.2, 0.3, 0.0, -0.8, 0.0, 0.0],
    }
    plant = {'model': 'mujoco', 'mujoco.model': str(model), 'joints': JOINTS,
             'sample_period': 0.001, 'mujoco.meshes': 'skip',
             'mujoco.payload_body': 'payload', 'mujoco.payload_mass': 1.0,
             'initial_position': [0.0, 0.2, 0.3, 0.0, -0.8, 0.0, 0.0]}
    return controller, plant
