# Source this file to get the suite's environment: the .venv and the colcon install space.
#   source scripts/env.sh        (from bash, at the repository root or anywhere)
#   PYTHON=python3.12 source scripts/env.sh   (the spaces of another interpreter, see spaces.sh)
# With --no-install the install space is not required yet (used by setup.sh before building).
_impact_root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
# shellcheck source=scripts/spaces.sh
source "$_impact_root/scripts/spaces.sh"
# shellcheck disable=SC1091
source "$IMPACT_VENV/bin/activate"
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
mkdir -p "$IMPACT_LOG"
export ROS_LOG_DIR="${ROS_LOG_DIR:-$IMPACT_LOG/ros}"
if [ "${1:-}" != "--no-install" ]; then
  if [ -f "$IMPACT_INSTALL/setup.bash" ]; then
    # colcon's scripts read unset variables
    set +u
    # shellcheck disable=SC1091
    source "$IMPACT_INSTALL/setup.bash"
  else
    echo "$IMPACT_INSTALL missing: run scripts/setup.sh first" >&2
  fi
fi
unset _impact_root
