#!/usr/bin/env bash
# Installs every Debian package that building, testing and running vvr needs.
# Idempotent: does nothing when all packages are already present.
set -euo pipefail

packages=(
    build-essential
    cmake
    ninja-build
    ccache
    pkg-config
    clang-format
    clang
    libfuzzer-14-dev
    libopencv-dev
    libavformat-dev
    libavcodec-dev
    libavutil-dev
    libswscale-dev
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
    libsqlite3-dev
    libmosquitto-dev
    mosquitto
    python3-gi
    gir1.2-gst-rtsp-server-1.0
    gstreamer1.0-plugins-base
    gstreamer1.0-plugins-good
    gstreamer1.0-plugins-ugly
    gstreamer1.0-rtsp
    openssl
    chromium
)

missing=()
for p in "${packages[@]}"; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
        missing+=("$p")
    fi
done

# Node.js for the browser tests: the machine's own if it has one, Debian's otherwise.
if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
    missing+=(nodejs npm)
fi

if [ "$(id -u)" -ne 0 ]; then
    SUDO=sudo
else
    SUDO=
fi

if [ ${#missing[@]} -gt 0 ]; then
    echo "install-deps: installing ${missing[*]}"
    export DEBIAN_FRONTEND=noninteractive
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# playwright-core (drives Debian's chromium in tests/browser), as locked.
cd "$(dirname "$0")/.."
if [ ! -f tests/browser/node_modules/playwright-core/package.json ]; then
    echo "install-deps: npm ci in tests/browser"
    npm ci --prefix tests/browser --no-audit --no-fund --loglevel=error
fi
