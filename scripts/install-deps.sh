#!/usr/bin/env bash
# Installs the Debian 12 packages the toolkit builds on, only those that are missing.
# Run as root (or with sudo). Nothing is downloaded from anywhere but Debian's archive.
set -euo pipefail

PACKAGES=(
  cmake ninja-build g++ pkg-config
  libtbb-dev
  libopenvdb-dev libboost-iostreams-dev   # OpenVDB's package forgets its Boost dependency
  libembree-dev
  libopenexr-dev
  zlib1g-dev libzstd-dev libpng-dev
  catch2 libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libassimp-dev libtinyxml2-dev          # mesh (OBJ, PLY) and Embree XML hair loaders
  embree-tools                           # furBall_A hair for tests and the example
  python3 python3-matplotlib             # dsm study and dsm plot draw with matplotlib (scripts/)
  python3-dev pybind11-dev python3-numpy python3-pytest  # import dsm (python/) and its tests
  openimageio-tools                      # tests read dsm export's deep EXRs with an independent reader
  slurm-wlm munge                        # dsm farm's test runs a one-node Slurm (tests/farm)
  man-db                                 # the man page's test renders it (man -l)
)

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  SUDO="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
