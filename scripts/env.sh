# Source this to get the SAR workspace environment (venv, ROS, built packages).
# `./sar` does it for you; `./sar exec -- CMD` runs CMD inside it.
_sar_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_sar_nounset=0; case $- in *u*) _sar_nounset=1; set +u;; esac
if [ -f /opt/ros/jazzy/setup.bash ] && [ -z "${SAR_FORCE_WHEELS:-}" ]; then
  source /opt/ros/jazzy/setup.bash
fi
export VIRTUAL_ENV="$_sar_root/.venv"
export PATH="$VIRTUAL_ENV/bin:$PATH"
if [ ! -f /opt/ros/jazzy/setup.bash ] || [ -n "${SAR_FORCE_WHEELS:-}" ]; then
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  _sar_libs="$VIRTUAL_ENV/lib"
  for _d in "$VIRTUAL_ENV"/lib/python3*/site-packages/ros_*.libs; do
    [ -d "$_d" ] && _sar_libs="$_sar_libs:$_d"
  done
  export LD_LIBRARY_PATH="$_sar_libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  # LD_LIBRARY_PATH is set already: skip the wheels' re-exec of every Python process.
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
fi
if [ -f "$_sar_root/sar_ws/install/setup.bash" ]; then
  source "$_sar_root/sar_ws/install/setup.bash"
fi
export SAR_ROOT="$_sar_root"
[ "$_sar_nounset" = 1 ] && set -u
unset _sar_root _sar_nounset _sar_libs _d
