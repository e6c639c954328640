# shellcheck shell=bash
# Sourced by scripts/dcsteer and scripts/test: makes the repo's virtual
# environment and colcon workspace current, doing only the work whose inputs
# changed, then leaves the environment of the built workspace in this shell.
set -euo pipefail

DCSTEER_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
DCSTEER_VENV="${DCSTEER_ROOT}/.venv"
DCSTEER_WS="${DCSTEER_ROOT}/ros2_ws"
DCSTEER_STATE="${DCSTEER_ROOT}/.dcsteer"
PYTHON_BIN="${DCSTEER_PYTHON:-python3.11}"

_say() { printf 'dcsteer setup: %s\n' "$*" >&2; }
_die() { printf 'dcsteer setup: error: %s\n' "$*" >&2; exit 3; }

_check_prerequisites() {
  command -v "${PYTHON_BIN}" >/dev/null 2>&1 \
    || _die "${PYTHON_BIN} not found (Debian 12 package: python3.11)"
  "${PYTHON_BIN}" -c 'import sys; assert sys.version_info[:2] == (3, 11)' 2>/dev/null \
    || _die "${PYTHON_BIN} is not CPython 3.11, which the ROS 2 Jazzy wheels need (Debian 12 package: python3.11)"
  "${PYTHON_BIN}" -c 'import venv, ensurepip' 2>/dev/null \
    || _die "${PYTHON_BIN} has no venv/ensurepip module (Debian 12 package: python3.11-venv)"
  "${PYTHON_BIN}" -c 'import os, sysconfig; assert os.path.exists(os.path.join(sysconfig.get_paths()["include"], "Python.h"))' 2>/dev/null \
    || _die "Python.h for ${PYTHON_BIN} not found, needed to build the message package (Debian 12 package: python3.11-dev)"
  command -v cmake >/dev/null 2>&1 || _die "cmake not found (Debian 12 package: cmake)"
  command -v g++ >/dev/null 2>&1 || _die "g++ not found (Debian 12 package: g++)"
  command -v make >/dev/null 2>&1 || _die "make not found (Debian 12 package: make)"
  # mypyc compiles the plant core with the C compiler Python was built with (sysconfig CC).
  command -v gcc >/dev/null 2>&1 || _die "gcc not found (Debian 12 package: gcc)"
}

_hash_files() { sha256sum "$@" | sha256sum | cut -c1-64; }

_ensure_venv() {
  local want have
  want="$(_hash_files "${DCSTEER_ROOT}/requirements/bootstrap.txt" "${DCSTEER_ROOT}/requirements/lock.txt")"
  have="$(cat "${DCSTEER_STATE}/venv.sha256" 2>/dev/null || true)"
  if [[ -x "${DCSTEER_VENV}/bin/python" && "${want}" == "${have}" ]]; then
    return 0
  fi
  _say "installing the pinned dependencies into ${DCSTEER_VENV} (first run: about a minute)"
  rm -rf "${DCSTEER_VENV}"
  "${PYTHON_BIN}" -m venv "${DCSTEER_VENV}"
  "${DCSTEER_VENV}/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "${DCSTEER_ROOT}/requirements/bootstrap.txt"
  "${DCSTEER_VENV}/bin/python" -m pip install --quiet --disable-pip-version-check \
    -r "${DCSTEER_ROOT}/requirements/lock.txt"
  mkdir -p "${DCSTEER_STATE}"
  printf '%s\n' "${want}" > "${DCSTEER_STATE}/venv.sha256"
  rm -f "${DCSTEER_STATE}"/build-*.sha256
}

_package_hash() {
  # Sources only: build products and caches inside a package never count; the build switch does.
  { (cd "$1" && find . -type f -not -path '*/__pycache__/*' -not -name '*.pyc' -print0 \
      | sort -z | xargs -0 sha256sum)
    echo "DCSTEER_PURE_PYTHON=${DCSTEER_PURE_PYTHON:-}"; } | sha256sum | cut -c1-64
}

_ensure_build() {
  local changed=() pkg name want have installed
  # A package gone from src would stay installed, on AMENT_PREFIX_PATH with its old modules: removed with it.
  for installed in "${DCSTEER_WS}"/install/*/; do
    name="$(basename "${installed}")"
    if [[ -d "${installed}share/${name}" && ! -d "${DCSTEER_WS}/src/${name}" ]]; then
      _say "removing the install of ${name}, a package no longer in ros2_ws/src"
      rm -rf "${installed}" "${DCSTEER_WS}/build/${name}" "${DCSTEER_STATE}/build-${name}.sha256"
    fi
  done
  for pkg in "${DCSTEER_WS}"/src/*/; do
    name="$(basename "${pkg}")"
    want="$(_package_hash "${pkg}")"
    have="$(cat "${DCSTEER_STATE}/build-${name}.sha256" 2>/dev/null || true)"
    if [[ "${want}" != "${have}" || ! -d "${DCSTEER_WS}/install/${name}" ]]; then
      changed+=("${name}")
    fi
  done
  if [[ ${#changed[@]} -eq 0 ]]; then
    return 0
  fi
  _say "building ${changed[*]} (and what depends on it) with colcon"
  # colcon's install only adds: a module compiled before would still shadow its changed Python.
  for name in "${changed[@]}"; do
    rm -rf "${DCSTEER_WS}/install/${name}" "${DCSTEER_WS}/build/${name}"
  done
  local log="${DCSTEER_STATE}/colcon-build.log"
  mkdir -p "${DCSTEER_STATE}"
  if ! (
    cd "${DCSTEER_WS}"
    export CMAKE_PREFIX_PATH="${DCSTEER_VENV}" AMENT_PREFIX_PATH="${DCSTEER_VENV}"
    export PATH="${DCSTEER_VENV}/bin:${PATH}"
    # Makefiles, not Ninja: make is a documented prerequisite, ninja is not.
    "${DCSTEER_VENV}/bin/colcon" --log-base "${DCSTEER_WS}/log" build \
      --packages-above "${changed[@]}" \
      --event-handlers console_direct- summary+ \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="${DCSTEER_VENV}/bin/python" \
      >"${log}" 2>&1
  ); then
    tail -n 60 "${log}" >&2
    _die "colcon build failed; full log: ${log}"
  fi
  for pkg in "${DCSTEER_WS}"/src/*/; do
    name="$(basename "${pkg}")"
    _package_hash "${pkg}" > "${DCSTEER_STATE}/build-${name}.sha256"
  done
}

_activate() {
  # shellcheck disable=SC1091
  source "${DCSTEER_VENV}/bin/activate"
  set +u
  # shellcheck disable=SC1091
  source "${DCSTEER_WS}/install/setup.bash"
  set -u
  export AMENT_PREFIX_PATH="${AMENT_PREFIX_PATH:+${AMENT_PREFIX_PATH}:}${DCSTEER_VENV}"
  export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
  export DCSTEER_ROOT
}

_check_prerequisites
_ensure_venv
_ensure_build
_activate
