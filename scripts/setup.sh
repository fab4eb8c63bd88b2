#!/usr/bin/env bash
# Installs every Debian 12 package cuetrack needs to build, test and run its
# demo (idempotent: apt-get runs only when something is missing), then
# configures and builds into build/.
#   scripts/setup.sh            # packages + build
#   CUETRACK_SKIP_BUILD=1 scripts/setup.sh   # packages only
#   CUETRACK_WITH_TRAINING=1 / CUETRACK_WITH_BROWSER=1: also PyTorch / Chromium
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake ninja-build ccache pkg-config git
  libopencv-dev opencv-doc libtbb-dev libeigen3-dev libv4l-dev libsystemd-dev
  nlohmann-json3-dev libyaml-cpp-dev libcli11-dev libspdlog-dev
  libgtest-dev libgmock-dev libbenchmark-dev libboost-dev
  clang libclang-rt-14-dev
  netcat-openbsd systemd
  libmosquitto-dev mosquitto mosquitto-clients
  python3-gi gir1.2-gst-rtsp-server-1.0 gstreamer1.0-plugins-base gstreamer1.0-plugins-good gstreamer1.0-libav
  python3-numpy python3-scipy  # bench/reference_trackers (SORT, ByteTrack, OC-SORT) and their test
  python3-prometheus-client  # an independent parser of /metrics in tests/net (http_endpoints_test.cc)
  libxnnpack-dev libpthreadpool-dev libonnx-dev libprotobuf-dev  # the CNN's inference library and ONNX reader
)

# Training the models (and its CI smoke test) needs PyTorch.
if [ "${CUETRACK_WITH_TRAINING:-0}" = 1 ]; then
  PACKAGES+=(python3-torch python3-onnx python3-numpy python3-pil python3-matplotlib libopenblas0-pthread)
  PACKAGES+=(python3-opencv)  # cv::dnn runs the distillation teacher (training/teacher.py)
fi
# The live viewer's browser test.
if [ "${CUETRACK_WITH_BROWSER:-0}" = 1 ]; then
  PACKAGES+=(chromium)
  # A Node.js that came with the machine (not from Debian) is kept as it is.
  command -v npm >/dev/null || PACKAGES+=(nodejs npm)
fi

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

[ "${CUETRACK_SKIP_BUILD:-0}" = 1 ] && exit 0
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo
cmake --build build -j"$(nproc)"
