#!/usr/bin/env bash
# Installs every Debian 12 package rtbench needs. Idempotent: packages already present are skipped,
# and nothing is downloaded when everything is there. Run as root (or with sudo available).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)

# Build tools, libraries, test and benchmark frameworks, plotting; Slurm and munge for the local
# cluster of scripts/slurm/ (its tests).
pkgs=(
  build-essential cmake ninja-build pkg-config git
  libglm-dev nlohmann-json3-dev libcli11-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libembree-dev libtbb-dev
  libopenimageio-dev openimageio-tools
  libvulkan-dev glslang-tools glslang-dev spirv-tools vulkan-validationlayers vulkan-tools
  python3 python3-matplotlib python3-numpy
  clang-14 libclang-rt-14-dev
  valgrind clang-format
  munge slurmctld slurmd slurm-client
)

sudo_=""
if [ "$(id -u)" != 0 ]; then
  command -v sudo >/dev/null || { echo "setup: run as root or install sudo" >&2; exit 1; }
  sudo_=sudo
fi

missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

# lavapipe with ray tracing needs Mesa 25 from bookworm-backports (Debian 12's Mesa 22.3 has none).
mesa_ok=0
v=$(dpkg-query -W -f='${Version}' mesa-vulkan-drivers 2>/dev/null || true)
case "$v" in 2[4-9].*|[3-9][0-9].*) mesa_ok=1 ;; esac

if [ ${#missing[@]} -eq 0 ] && [ $mesa_ok = 1 ]; then
  echo "setup: all packages present"
  exit 0
fi

export DEBIAN_FRONTEND=noninteractive
if [ $mesa_ok = 0 ]; then
  if [ -x "$here/../../shared/scripts/add-backports.sh" ] || [ -f "$here/../../shared/scripts/add-backports.sh" ]; then
    $sudo_ bash "$here/../../shared/scripts/add-backports.sh"
  elif [ ! -f /etc/apt/sources.list.d/bookworm-backports.list ]; then
    uri=$(awk '/^URIs:/ && $2 !~ /security/ {print $2; exit}' /etc/apt/sources.list.d/*.sources 2>/dev/null || true)
    [ -n "$uri" ] || uri=$(awk '$1=="deb" && $0 !~ /security/ {print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
    [ -n "$uri" ] || { echo "setup: no Debian mirror found to add bookworm-backports" >&2; exit 1; }
    echo "deb $uri bookworm-backports main" | $sudo_ tee /etc/apt/sources.list.d/bookworm-backports.list >/dev/null
  fi
fi

echo "setup: installing ${missing[*]:-}$([ $mesa_ok = 0 ] && echo " mesa-vulkan-drivers (bookworm-backports)")"
$sudo_ apt-get update -qq
if [ ${#missing[@]} -gt 0 ]; then
  $sudo_ apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if [ $mesa_ok = 0 ]; then
  $sudo_ apt-get install -y -qq --no-install-recommends -t bookworm-backports mesa-vulkan-drivers
fi
echo "setup: done"
