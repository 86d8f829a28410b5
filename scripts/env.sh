# Source this file to get the suite's environment: the .venv and the colcon install space.
#   source scripts/env.sh        (from bash, at the repository root or anywhere)
# With --no-install the install space is not required yet (used by setup.sh before building).
_impact_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck disable=SC1091
source "$_impact_root/.venv/bin/activate"
if [ "${ROS_DISTRO:-}" != "jazzy" ]; then
  # The PyPI wheels install an ament prefix at the venv root.
  case ":${AMENT_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}";; esac
  case ":${CMAKE_PREFIX_PATH:-}:" in *":$VIRTUAL_ENV:"*) ;; *)
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}";; esac
fi
# One BLAS thread: the suite's linear algebra is on matrices of 3 to 7 rows, where OpenBLAS's
# thread pool only costs (measured on this shared 2-core machine: scipy's 7x7 matrix exponential
# 37 us single-threaded, 140-1900 us with the default pool under load).
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
mkdir -p "$_impact_root/log"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$_impact_root/log/ros}"
if [ "${1:-}" != "--no-install" ]; then
  if [ -f "$_impact_root/install/setup.bash" ]; then
    # colcon's scripts read unset variables
    set +u
    # shellcheck disable=SC1091
    source "$_impact_root/install/setup.bash"
  else
    echo "install/ missing: run scripts/setup.sh first" >&2
  fi
fi
unset _impact_root
