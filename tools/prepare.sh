#!/usr/bin/env bash
# Prepares a fresh Debian 12 + Python 3.11 machine for lidar_fhwa; safe to run again.
# Steps: Debian packages, venv from requirements.txt, the ROS 2 wheels' CMake patch, the colcon
# build, and a cached copy of the sourced environment so later starts skip `setup.bash`.
set -euo pipefail

root="$1"
venv="$root/.venv"
say() { printf '[prepare] %s\n' "$*"; }

# Debian packages: libusb for Open3D; venv support for the system Python.
missing=()
dpkg -s libusb-1.0-0 >/dev/null 2>&1 || missing+=(libusb-1.0-0)
python3 -c 'import ensurepip' >/dev/null 2>&1 || missing+=(python3-venv)
if ((${#missing[@]})); then
  say "apt-get install ${missing[*]}"
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

python3 - <<'EOF'
import sys
if sys.version_info[:2] != (3, 11):
    sys.exit(f"lidar_fhwa needs Python 3.11 (the ROS 2 Jazzy wheels are cp311); found {sys.version.split()[0]}")
EOF

if [[ ! -x "$venv/bin/python" ]]; then
  say "creating the venv in .venv"
  python3 -m venv "$venv"
fi
say "installing pinned requirements (first time: a few minutes)"
"$venv/bin/python" -m pip install -q --disable-pip-version-check -r "$root/requirements.txt"

# The message packages' exported CMake targets name the wheel builder's include paths; point
# them at this interpreter's (ROS2_ON_PIP.md, "One patch after install").
"$venv/bin/python" - "$venv" <<'EOF'
import pathlib, sys, sysconfig
import numpy
venv = pathlib.Path(sys.argv[1])
swaps = {
    "/opt/python/cp311-cp311/include/python3.11": sysconfig.get_paths()["include"],
    "/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include": numpy.get_include(),
}
patched = 0
for path in venv.glob("share/*/cmake/*.cmake"):
    text = path.read_text()
    new = text
    for old, fresh in swaps.items():
        new = new.replace(old, fresh)
    if new != text:
        path.write_text(new)
        patched += 1
print(f"[prepare] CMake patch: {patched} files rewritten")
EOF

say "colcon build"
mkdir -p "$root/log"
cd "$root"
(
  # shellcheck disable=SC1091
  source "$venv/bin/activate"
  export CMAKE_PREFIX_PATH="$VIRTUAL_ENV" AMENT_PREFIX_PATH="$VIRTUAL_ENV"
  colcon --log-base "$root/log" build --base-paths . lidar_fhwa_msgs vendor/tf2_msgs \
    --build-base "$root/build" --install-base "$root/install" \
    --event-handlers console_direct- console_cohesion- status- \
    --cmake-args -DPython3_EXECUTABLE="$venv/bin/python" -DBUILD_TESTING=OFF >"$root/log/colcon_build.txt" 2>&1 \
    || { tail -n 40 "$root/log/colcon_build.txt"; exit 1; }
)

# Cache the environment that `install/setup.bash` makes, so each start is a plain `source`.
# Path-like variables are prepended to, so a command run inside keeps what its caller had.
(
  unset PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH LD_LIBRARY_PATH COLCON_PREFIX_PATH
  # shellcheck disable=SC1091
  source "$venv/bin/activate"
  export AMENT_PREFIX_PATH="$VIRTUAL_ENV" CMAKE_PREFIX_PATH="$VIRTUAL_ENV"
  set +u
  # shellcheck disable=SC1091
  source "$root/install/setup.bash"
  set -u
  printf 'export PATH=%q"${PATH:+:$PATH}"\n' "$venv/bin"
  for name in PYTHONPATH AMENT_PREFIX_PATH CMAKE_PREFIX_PATH LD_LIBRARY_PATH COLCON_PREFIX_PATH; do
    value="${!name:-}"
    value="${value%:}"
    if [[ -n "$value" ]]; then printf 'export %s=%q"${%s:+:$%s}"\n' "$name" "$value" "$name" "$name"; fi
  done
  printf 'export VIRTUAL_ENV=%q\n' "$VIRTUAL_ENV"
  printf 'export RMW_IMPLEMENTATION=rmw_fastrtps_cpp\n'
  # The ROS wheels' bootstrap re-executes Python once with the ROS library path; a caller that
  # already went through it must not stop its children from doing the same.
  printf 'unset _ROS_WHEELS_BOOTSTRAP_COMPLETE\n'
) >"$venv/lidar_fhwa.env"
say "ready"
