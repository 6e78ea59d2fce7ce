#!/usr/bin/env bash
# The decoded content of every kind of file pixent writes, for a fixed set of runs:
# each file's resolution, channels, header attributes and the SHA-1 of its decoded
# pixels or deep samples, as `iinfo -v --hash` prints them. Compressed bytes are left
# out: igzip picks its kernels by the CPU (docs/hardening.md), the decoded data does
# not change.
#
#   reference_outputs.sh BIN_DIR PLUGIN_DIR > list     prints the list
#   reference_outputs.sh BIN_DIR PLUGIN_DIR LIST       exits 1 if it differs from LIST
set -euo pipefail

bin=$1
plugin_dir=$2
expected=${3:+$(realpath "$3")}
repo=$(cd "$(dirname "$0")/../.." && pwd)
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
export OIIO_LIBRARY_PATH=$plugin_dir

run() { "$@" --quiet > /dev/null; }

cd "$scratch"
# Two pixent-render runs: the paper's workflow (--paper, the defaults before the quality
# study chose sigma3 over 3 passes), and three passes of another criterion; each keeps
# every deep file and every PNG map
run "$bin/pixent-render" "$repo/data/cornell-box/cornell-box.gltf" -o render-cb \
    --width 40 --seed 3 --paper --keep-deep all --png all
run "$bin/pixent-render" "$repo/data/critical/critical.gltf" -o render-critical \
    --width 32 --passes 3 --criterion CB --budget 12 --keep-deep all --png all
# The three steps by hand, on a textured third-party scene
scene="$repo/data/CornellBox-Vinc3r/cornellBox-2.80-Eevee-gltf.gltf"
run "$bin/pixent-trace" "$scene" --width 32 --spp 4 --seed 7 -o step1.exr \
    --deep step1.deep.exr
run "$bin/pixent-sample" step1.deep.exr --maps step2.maps.exr -o step2.spp.exr \
    --criterion p --budget 8 --png step2-png
run "$bin/pixent-trace" "$scene" --spp-map step2.spp.exr --resume step1.deep.exr \
    -o step3.exr --deep step3.deep.exr --deep-compression rle
# A third-party deep file through the processor
run "$bin/pixent-sample" "$repo/data/deep/openexr/11.deep.exr" --maps thirdparty.maps.exr \
    -o thirdparty.spp.exr --delta 0.3 --blend C+CgL
# The plugin's channels, with and without options
oiiotool step1.deep.exr.pixent --ch CB,blend,var -o plugin.exr
oiiotool -iconfig pixent:delta 0.25 -iconfig pixent:blend CB+Cg \
    render-cb/final.deep.exr.pixent -o plugin-options.exr

# Every image, by name: absolute paths of this run's folders made relative
list() {
    find . -type f \( -name '*.exr' -o -name '*.png' \) | LC_ALL=C sort | while read -r f; do
        # oiiotool and the flat images carry the time of the run, and these its length
        iinfo -v --hash "$f" |
            grep -v -e "^ *DateTime: " -e "^ *utcOffset: " -e "^ *pixent:render_time: " |
            sed -e "s|$repo|<repo>|g" -e "s|$scratch|<scratch>|g"
    done
}
if [[ -z $expected ]]; then
    list
else
    list > actual.txt
    if ! diff -u "$expected" actual.txt; then
        echo "reference_outputs: the decoded outputs differ from $expected" >&2
        exit 1
    fi
fi
