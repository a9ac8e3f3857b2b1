#!/usr/bin/env bash
# Builds a self-contained rtbench folder for headless GPU nodes that have only the driver
# (the H100 node: Ubuntu 24.04, NVIDIA driver, no OpenImageIO, no internet):
#   bin/  rt-naive, rt-vulkan, and rt-embree, rtbench, rtbench-stability, vulkan_bench, rtb_ceiling_bench,
#         rtb_vulkan_ceiling_bench, rt-vulkan-probe, rt-compare, the
#         GLSL shading probe test and the behaviour lock test when this build has them, with RPATH $ORIGIN/../lib
#   lib/  the non-system shared libraries they need (Embree, TBB, Google Benchmark, ...); never a
#         Vulkan driver (ICD) and no OpenImageIO (the bundle writes PFM/PPM)
#   lib/vulkan/libvulkan.so.1   the Vulkan loader, used only when the host has none
#   run.sh  finds the NVIDIA ICD and runs a program:  ./run.sh rt-vulkan --mode pipeline --out x.pfm
# and OUT_DIR.tar.xz, the same folder packed (about 11 MiB against 49: Embree's library is most of it),
# which is what travels to a node (scripts/gpu_node_run.sh unpacks it when the folder is missing).
# The glibc and libstdc++ of Debian 12 are older than Ubuntu 24.04's, so those stay with the host.
#
# usage: scripts/gpu_bundle.sh [OUT_DIR]     (default out/gpu-bundle; build tree in out/gpu-bundle-build)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/out/gpu-bundle}
build=${RTB_BUNDLE_BUILD_DIR:-$root/out/gpu-bundle-build}
limit_mib=64

cmake -S "$root" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
  -DRTB_WITH_OIIO=OFF -DRTB_WITH_TESTS=ON \
  -DCMAKE_BUILD_WITH_INSTALL_RPATH=ON '-DCMAKE_INSTALL_RPATH=$ORIGIN/../lib' >/dev/null
targets=$(ninja -C "$build" -t targets all | sed -n 's/^\([A-Za-z0-9_-]*\): phony$/\1/p;s/^\([A-Za-z0-9_-]*\): CXX_EXECUTABLE_LINKER.*/\1/p')
wanted=()
for t in rt-naive rt-vulkan rt-embree rtbench rtbench-stability vulkan_bench rtb_engines_bench micro_bench rtb_ceiling_bench rtb_vulkan_ceiling_bench rt-vulkan-probe rt-compare \
         rtb_shading_probe_test rtb_render_lock_test; do
  grep -qx "$t" <<<"$targets" && wanted+=("$t")
done
for t in rt-naive rt-vulkan; do
  grep -qx "$t" <<<"$targets" || { echo "gpu_bundle: target $t missing (configure with RTB_WITH_VULKAN=ON)" >&2; exit 1; }
done
ninja -C "$build" -j"${RTB_JOBS:-2}" "${wanted[@]}"

rm -rf "$out"
mkdir -p "$out/bin" "$out/lib/vulkan"
for t in "${wanted[@]}"; do
  exe=$(find "$build" -type f -name "$t" -perm -u+x | head -n1)
  install -m 755 "$exe" "$out/bin/$t"
  strip --strip-unneeded "$out/bin/$t"
done

# Libraries the host provides (glibc family, the C++ runtime) or must provide (GPU drivers).
is_system() {
  case "$(basename "$1")" in
    ld-linux*|libc.so*|libm.so*|libdl.so*|libpthread.so*|librt.so*|libresolv.so*|libutil.so*) return 0 ;;
    libstdc++.so*|libgcc_s.so*|libvulkan.so*|libGL*|libEGL*|libnvidia*|libcuda*) return 0 ;;
  esac
  return 1
}
for f in "$out"/bin/*; do
  ldd "$f" | awk '/=> \// {print $3}' | while read -r lib; do
    is_system "$lib" && continue
    [ -e "$out/lib/$(basename "$lib")" ] || cp -L "$lib" "$out/lib/"
  done
done
if ldd "$out"/bin/* | grep -q "not found"; then
  ldd "$out"/bin/* | grep "not found" >&2
  echo "gpu_bundle: unresolved libraries" >&2
  exit 1
fi
chmod 644 "$out"/lib/*.so* 2>/dev/null || true
# rt-vulkan opens the loader at run time; carry one for hosts without libvulkan1.
# (awk reads all of its input: an early exit would fail the pipe under pipefail.)
loader=$(ldconfig -p | awk '/libvulkan.so.1 .*x86-64/ && !f {print $NF; f = 1}')
[ -n "$loader" ] || { echo "gpu_bundle: no libvulkan.so.1 here to carry (install libvulkan1)" >&2; exit 1; }
cp -L "$loader" "$out/lib/vulkan/libvulkan.so.1"

cat >"$out/run.sh" <<'RUN'
#!/usr/bin/env bash
# Runs one bundled program with the host's NVIDIA Vulkan driver:  ./run.sh rt-vulkan [args...]
# Set VK_DRIVER_FILES (or VK_ICD_FILENAMES) yourself to pick another driver.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
[ $# -ge 1 ] || { echo "usage: run.sh PROGRAM [ARGS...]; programs: $(ls "$here/bin" | tr '\n' ' ')" >&2; exit 2; }
prog=$1
shift
[ -x "$here/bin/$prog" ] || { echo "run.sh: no program $prog in $here/bin" >&2; exit 2; }
if [ -z "${VK_DRIVER_FILES:-}${VK_ICD_FILENAMES:-}" ]; then
  icd=""
  for f in /usr/share/vulkan/icd.d/nvidia_icd.json /etc/vulkan/icd.d/nvidia_icd.json \
           /usr/share/vulkan/icd.d/nvidia_icd.x86_64.json /etc/vulkan/icd.d/nvidia_icd.x86_64.json \
           /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json; do
    [ -f "$f" ] && { icd=$f; break; }
  done
  if [ -z "$icd" ]; then
    # Containers often mount the driver libraries without the ICD manifest: write one.
    glx=$(ldconfig -p 2>/dev/null | awk '/libGLX_nvidia.so.0 .*x86-64/ && !f {print $NF; f = 1}')
    if [ -n "$glx" ]; then
      icd=${TMPDIR:-/tmp}/rtbench_nvidia_icd.$$.json
      printf '{"file_format_version":"1.0.0","ICD":{"library_path":"%s","api_version":"1.3.0"}}\n' "$glx" >"$icd"
    fi
  fi
  if [ -n "$icd" ]; then
    export VK_DRIVER_FILES=$icd VK_ICD_FILENAMES=$icd
  else
    echo "run.sh: no NVIDIA Vulkan ICD found (nvidia_icd.json or libGLX_nvidia.so.0); using the loader's default search" >&2
  fi
fi
if ! ldconfig -p 2>/dev/null | grep 'libvulkan.so.1 ' >/dev/null; then
  export LD_LIBRARY_PATH="$here/lib/vulkan${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
fi
# NVIDIA's Vulkan driver (libGLX_nvidia.so.0) needs libglvnd. Driver-only containers may lack it
# (seen on the H100/H200 nodes: "Could not get 'vkCreateInstance' via 'vk_icdGetInstanceProcAddr'");
# carrying libGLdispatch alone did not help there, unpacking Debian's libglvnd0, libglx0, libegl1,
# libgl1, libopengl0 and libgles2 packages into / did (scripts/gpu_node_run.sh does it from .gl/).
if ! ldconfig -p 2>/dev/null | grep 'libGLdispatch.so.0 ' >/dev/null; then
  echo "run.sh: warning: no libglvnd (libGLdispatch.so.0) on this host; NVIDIA's Vulkan driver will not load" >&2
fi
exec "$here/bin/$prog" "$@"
RUN
chmod 755 "$out/run.sh"

size_kib=$(du -sk "$out" | cut -f1)
tar cf - -C "$(dirname "$out")" "$(basename "$out")" | xz -T"${RTB_JOBS:-2}" -6 >"$out.tar.xz.partial"
mv "$out.tar.xz.partial" "$out.tar.xz"
packed_kib=$(du -sk "$out.tar.xz" | cut -f1)
echo "gpu_bundle: $out: $(ls "$out/bin" | tr '\n' ' ')($((size_kib / 1024)) MiB; $out.tar.xz $((packed_kib / 1024)) MiB)"
if [ "$packed_kib" -gt $((limit_mib * 1024)) ]; then
  echo "gpu_bundle: packed bundle is $((packed_kib / 1024)) MiB, over the ${limit_mib} MiB a device call carries" >&2
  exit 1
fi
