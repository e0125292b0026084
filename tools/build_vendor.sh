#!/usr/bin/env bash
# The ROS 2 pieces that have no PyPI wheel, built once into the venv from upstream sources
# (the vendor folder's README says what they are and what was checked):
#   launch, launch_xml, launch_yaml, launch_ros   pure Python: pip install --no-deps
#   control_msgs, composition_interfaces          interface packages: colcon build, installed
#                                                 into the venv prefix (--merge-install), so
#                                                 the venv's python imports them and the ROS
#                                                 wheels' loader finds their libraries in
#                                                 <venv>/lib with no PYTHONPATH/LD_LIBRARY_PATH
# Usage: tools/build_vendor.sh VENV VENDOR_DIR STAMP
# Without VENDOR_DIR: one line saying so, exit 0 (the package runs without these pieces).
# The stamp is written only after everything installed and imported. make rebuilds when
# requirements-vendor.txt or the vendor README changes: after a change to this script that
# needs a rebuild, bump the build number in requirements-vendor.txt's first line.
set -euo pipefail

venv=$(cd "$1" && pwd)
vendor=$2
stamp=$3
here=$(cd "$(dirname "$0")/.." && pwd)

if [ ! -f "$vendor/README.md" ]; then
  echo "tdc_control: no $vendor (upstream launch, launch_ros, control_msgs sources):" \
       "launch files and control_msgs features unavailable, their tests skip"
  exit 0
fi
vendor=$(cd "$vendor" && pwd)
python=$venv/bin/python
work=$venv/vendor-build
start=$(date +%s)
echo "tdc_control: building launch, launch_ros, control_msgs from $vendor (once: ~3 min on 2 idle cores, more under load)"

# the source trees are read-only (CI): copy them where pip and colcon may write
rm -rf "$work"
mkdir -p "$work/src"
for tree in launch launch_ros control_msgs rcl_interfaces; do
  cp -r "$vendor/$tree" "$work/src/$tree"
done
chmod -R u+w "$work/src"

"$venv/bin/pip" install -q -r "$here/requirements-vendor.txt"
for pkg in launch/launch launch/launch_xml launch/launch_yaml launch_ros/launch_ros; do
  "$venv/bin/pip" install -q --no-deps --no-build-isolation "$work/src/$pkg"
done

# The wheels' CMake exports name the include directories of the machine they were built on;
# CMake refuses them as non-existent: point them at this venv's Python and numpy.
py_include=$("$python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
np_include=$("$python" -c 'import numpy; print(numpy.get_include())')
{ grep -rlZ --include='*.cmake' '/opt/python/cp311-cp311' "$venv/share" || true; } \
  | xargs -0 -r sed -i \
      -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_include#g" \
      -e "s#/opt/python/cp311-cp311/include/python3.11#$py_include#g"

# colcon from the venv, the venv as the only prefix (AMENT/CMAKE_PREFIX_PATH), the build and
# the colcon log beside the copied sources; the packages' own tests are not built
(
  cd "$work"
  export AMENT_PREFIX_PATH=$venv CMAKE_PREFIX_PATH=$venv PATH=$venv/bin:$PATH
  "$venv/bin/colcon" --log-base "$work/log" build --merge-install --install-base "$venv" \
    --build-base "$work/build" --base-paths "$work/src/control_msgs" "$work/src/rcl_interfaces" \
    --packages-select control_msgs composition_interfaces \
    --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$python" \
      -DCMAKE_BUILD_TYPE=Release > "$work/colcon.log" 2>&1 \
    || { tail -40 "$work/colcon.log"; echo "tdc_control: vendor build failed (log: $work/colcon.log)"; exit 1; }
)

# what the package needs, imported as the nodes and tests will (a fresh interpreter, no env)
env -u PYTHONPATH -u LD_LIBRARY_PATH -u AMENT_PREFIX_PATH "$python" -c '
import composition_interfaces.srv, control_msgs.action, control_msgs.msg, launch, launch_ros
from rclpy.type_support import check_for_type_support
check_for_type_support(control_msgs.msg.JointTrajectoryControllerState)
check_for_type_support(control_msgs.action.FollowJointTrajectory)'
rm -rf "$work/build"          # ~100 MB of objects; the sources and logs stay for inspection
touch "$stamp"
echo "tdc_control: vendor build done in $(( $(date +%s) - start )) s"
