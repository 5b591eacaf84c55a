#!/usr/bin/env bash
# Installs the Debian 12 packages auvslam needs to build and test, and only
# those that are missing (so a second run is instant). Run as root.
set -euo pipefail

PACKAGES=(
  g++ cmake make pkg-config
  libeigen3-dev libceres-dev libsuitesparse-dev libnanoflann-dev
  libyaml-cpp-dev libcli11-dev nlohmann-json3-dev libgeographiclib-dev
  libgtest-dev libbenchmark-dev zlib1g-dev libgdal-dev
  clang-14 libfuzzer-14-dev libclang-rt-14-dev
  chromium
  slurmctld slurmd slurm-client munge
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
