#!/usr/bin/env bash
# Installs the Debian packages restock needs (only those missing), then configures and builds.
# Usage: ./setup.sh [BUILD_DIR] [extra cmake args...]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:-"$here/build"}
[ $# -gt 0 ] && shift
case "$build" in /*) ;; *) build="$here/$build" ;; esac

packages=(
  build-essential cmake pkg-config python3 clang-format
  libeigen3-dev libsuitesparse-dev libsimbody-dev liburdfdom-dev libapriltag-dev
  libopencv-dev libosmesa6-dev libyaml-cpp-dev libcli11-dev libfmt-dev nlohmann-json3-dev
  libgtest-dev libgmock-dev libbenchmark-dev libedit-dev libpng-dev libjemalloc-dev gringo clang
  libsqlite3-dev sqlite3 zlib1g-dev
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "restock setup: installing ${missing[*]}" >&2
  sudo_cmd=""
  [ "$(id -u)" -eq 0 ] || sudo_cmd="sudo"
  export DEBIAN_FRONTEND=noninteractive
  $sudo_cmd dpkg --configure -a || true
  $sudo_cmd apt-get update -q
  $sudo_cmd apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

cmake -S "$here" -B "$build" -DCMAKE_BUILD_TYPE="${RESTOCK_BUILD_TYPE:-Release}" "$@" >/dev/null
cmake --build "$build" -j2
