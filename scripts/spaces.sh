# Sourced by setup.sh and env.sh: where the venv and the colcon spaces of the chosen Python live.
#   PYTHON unset, or the same minor version as `python3`:  .venv  build/  install/  log/
#   any other Python (PYTHON=python3.12 on a 3.11 machine): .venv-py3.12  build-py3.12/ ...
# so each interpreter has its own venv and build space and switching never rebuilds the other.
_impact_python=${PYTHON:-python3}
_impact_ver=$("$_impact_python" -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null) || {
  echo "PYTHON=$_impact_python: not a working Python interpreter" >&2
  return 1 2>/dev/null || exit 1
}
_impact_default_ver=$(python3 -c 'import sys; print("%d.%d" % sys.version_info[:2])' 2>/dev/null || true)
if [ "$_impact_ver" = "$_impact_default_ver" ]; then IMPACT_SUFFIX=""; else IMPACT_SUFFIX="-py$_impact_ver"; fi
IMPACT_PYTHON=$_impact_python
IMPACT_PYVER=$_impact_ver
IMPACT_VENV="$_impact_root/.venv$IMPACT_SUFFIX"
IMPACT_BUILD="$_impact_root/build$IMPACT_SUFFIX"
IMPACT_INSTALL="$_impact_root/install$IMPACT_SUFFIX"
IMPACT_LOG="$_impact_root/log$IMPACT_SUFFIX"
export IMPACT_SUFFIX IMPACT_PYTHON IMPACT_PYVER IMPACT_VENV IMPACT_BUILD IMPACT_INSTALL IMPACT_LOG
unset _impact_python _impact_ver _impact_default_ver
