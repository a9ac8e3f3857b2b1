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
  chromium-headless-shell python3-venv
)
# The HTML reports' browser tests (scripts/report_test.py --browser) drive Debian's headless Chromium with
# Playwright for Python, from PyPI into a venv (Debian 12's python3 refuses pip installs; no browser download).
venv=${RTB_BROWSER_VENV:-/opt/rtbench-venv}
playwright_version=1.65.2
browser_venv() {
  if "$venv/bin/python" -c "import sys, importlib.metadata as m, playwright.sync_api
sys.exit(m.version('playwright') != '$playwright_version')" 2>/dev/null; then
    return
  fi
  echo "setup: Playwright $playwright_version for Python in $venv"
  $sudo_ /usr/bin/python3 -m venv "$venv"
  $sudo_ "$venv/bin/python" -m pip install -q --disable-pip-version-check "playwright==$playwright_version"
}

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
  browser_venv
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
browser_venv
echo "setup: done"
