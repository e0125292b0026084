# rosdep keys that ros/rosdistro does not define (checked 2026-12-15, see upstream_keys.yaml).
# Register once per machine, then `rosdep update`:
#   echo "yaml file://$PWD/rosdep/tdc_control.yaml" \
#     | sudo tee /etc/ros/rosdep/sources.list.d/50-tdc_control.list
# The pip package names are the ones requirements.txt pins for the pip path.
python3-control-pip:
  debian:
    pip:
      packages: [control]
  fedora:
    pip:
      packages: [control]
  ubuntu:
    pip:
      packages: [control]
python3-mcap-pip:
  debian:
    pip:
      packages: [mcap]
  fedora:
    pip:
      packages: [mcap]
  ubuntu:
    pip:
      packages: [mcap]
python3-mcap-ros2-support-pip:
  debian:
    pip:
      packages: [mcap-ros2-support]
  fedora:
    pip:
      packages: [mcap-ros2-support]
  ubuntu:
    pip:
      packages: [mcap-ros2-support]
# upstream's python3-numba has Debian and Ubuntu bionic/focal rules only (none for noble)
python3-numba-pip:
  debian:
    pip:
      packages: [numba]
  fedora:
    pip:
      packages: [numba]
  ubuntu:
    pip:
      packages: [numba]
# Debian (bookworm) and Ubuntu (noble) package the zstd bindings; elsewhere pip.
python3-zstandard:
  debian: [python3-zstandard]
  fedora: [python3-zstandard]
  ubuntu: [python3-zstandard]
  osx:
    pip:
      packages: [zstandard]
python3-foxglove-sdk-pip:
  debian:
    pip:
      packages: [foxglove-sdk]
  fedora:
    pip:
      packages: [foxglove-sdk]
  ubuntu:
    pip:
      packages: [foxglove-sdk]
python3-dask-distributed-pip:
  debian:
    pip:
      packages: [dask, distributed]
  fedora:
    pip:
      packages: [dask, distributed]
  ubuntu:
    pip:
      packages: [dask, distributed]
python3-pyarrow-pip:
  debian:
    pip:
      packages: [pyarrow]
  fedora:
    pip:
      packages: [pyarrow]
  ubuntu:
    pip:
      packages: [pyarrow]
