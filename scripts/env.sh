# Source me: the project's environment (venv, ROS packages built by colcon, localhost-only DDS).
# Usage: . scripts/env.sh
_mrsus_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
. "$_mrsus_root/.venv/bin/activate"
export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
if [ -f "$_mrsus_root/ros2_ws/install/setup.bash" ]; then
  _mrsus_u=$(set +o | grep nounset); set +u
  # shellcheck disable=SC1091
  . "$_mrsus_root/ros2_ws/install/setup.bash"
  eval "$_mrsus_u"
  # The console scripts live where `ros2 run` looks (lib/<pkg>); put them on PATH as well.
  for _mrsus_bin in "$_mrsus_root"/ros2_ws/install/*/lib/*/; do
    case ":$PATH:" in *":${_mrsus_bin%/}:"*) ;; *) PATH="${_mrsus_bin%/}:$PATH" ;; esac
  done
  export PATH
  # Import the packages from their sources, whatever the working directory. colcon's
  # symlinked build folder is a second path to the same files, and numba keys its cache by
  # the path, not the file: a test run from a package folder (which imports from there) and
  # the nodes it starts (which imported through ros2_ws/build) compiled every kernel twice.
  for _mrsus_pkg in "$_mrsus_root"/ros2_ws/src/*/package.xml; do
    _mrsus_pkg="${_mrsus_pkg%/package.xml}"
    case ":${PYTHONPATH:-}:" in *":$_mrsus_pkg:"*) ;; *) PYTHONPATH="$_mrsus_pkg${PYTHONPATH:+:$PYTHONPATH}" ;; esac
  done
  export PYTHONPATH
fi
# ROS traffic stays on this machine (docs/architecture.md, section 5).
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
if [ -z "${ROS_DOMAIN_ID:-}" ]; then
  export ROS_DOMAIN_ID=42 MRSUS_DOMAIN_DEFAULTED=1  # the demo's; benchmarks then pick their own
fi
# numba does not see edits to a kernel called from another module's cached kernel, so the
# cache lives under a hash of every source file that uses numba (found, not listed by hand).
_mrsus_hash=$(grep -rl --include='*.py' -e 'numba' "$_mrsus_root"/ros2_ws/src 2>/dev/null | sort | xargs cat 2>/dev/null | md5sum | cut -c1-12)
export NUMBA_CACHE_DIR="${NUMBA_CACHE_DIR:-$_mrsus_root/.cache/numba/$_mrsus_hash}"
export MPLBACKEND=Agg
unset _mrsus_root _mrsus_u _mrsus_hash _mrsus_bin _mrsus_pkg
