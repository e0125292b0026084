"""ament_python package tdc_control: the Python packages tdc_control and tdc_plant_sim."""

from glob import glob

from setuptools import find_packages, setup

package_name = 'tdc_control'

setup(
    name=package_name,
    version='0.1.0',
    package_dir={'': 'src'},
    packages=find_packages('src'),
    data_files=[
        ('share/ament_index/resource_index/packages', ['resource/' + package_name]),
        ('share/' + package_name, ['package.xml']),
        ('share/' + package_name + '/config', glob('config/*.yaml')),
        ('share/' + package_name + '/config/models', glob('config/models/*')),
        ('share/' + package_name + '/config/foxglove', glob('config/foxglove/*.json')),
        ('share/' + package_name + '/rosdep', glob('rosdep/*.yaml')),
        ('share/' + package_name + '/launch', glob('launch/*.launch.py')),
    ],
    install_requires=['setuptools', 'numpy', 'scipy', 'control', 'pyyaml', 'matplotlib',
                      'mcap', 'zstandard', 'rosbags', 'tqdm', 'dask[distributed]', 'pyarrow'],
    # Optional (tdc_control.optional says what needs each): the mujoco plant model, the 1-DOF
    # arm's compiled sub-step loop, the live view. 'test': what colcon test looks for.
    extras_require={'mujoco': ['mujoco'], 'fast': ['numba'], 'view': ['foxglove-sdk'],
                    'all': ['mujoco', 'numba', 'foxglove-sdk'], 'test': ['pytest']},
    zip_safe=True,
    maintainer='tdc_control maintainers',
    maintainer_email='tdc_control@example.com',
    description='Time-delay control (TDC, TDCIM, iPID, filtered TDC) for ROS 2 joints.',
    license='Apache-2.0',
    entry_points={
        'console_scripts': [
            'tdc = tdc_control.cli:main',
            'tdc_controller = tdc_control.ros.controller_node:main',
            'tdc_plant_sim = tdc_plant_sim.plant_node:main',
        ],
    },
)
