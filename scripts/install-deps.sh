#!/usr/bin/env bash
# Installs every Debian package that building, testing and running vvr needs.
# Idempotent: does nothing when all packages are already present.
set -euo pipefail

packages=(
    build-essential
    cmake
    ninja-build
    pkg-config
    clang-format
    libopencv-dev
    nlohmann-json3-dev
    libspdlog-dev
    libcli11-dev
    libgtest-dev
    libgmock-dev
    libbenchmark-dev
    libglm-dev
    libegl-dev
    libopengl-dev
    libgl-dev
    libegl-mesa0
    libgl1-mesa-dri
    glslang-tools
    libturbojpeg0-dev
    libwebsockets-dev
    openssl
    chromium
)

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$p")
    fi
done

if [ ${#missing[@]} -eq 0 ]; then
    exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
    SUDO=sudo
else
    SUDO=
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
