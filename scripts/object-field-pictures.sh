#!/usr/bin/env bash
# Before/after pictures of the object field: the paper's |I - R| against the
# first frame, and the adaptive background model (the default), rendered by
# `vvr render` from the same input and view.
#
#   scripts/object-field-pictures.sh [VVR] [OUT_DIR] [INPUT [FROM TO]]...
#
# Without inputs: the crowd-start and left-bag scenes, and vtest.avi from
# Debian's opencv-doc package when it is installed. Writes
# OUT_DIR/NAME-first-frame.png and OUT_DIR/NAME-background.png.
set -euo pipefail

vvr=${1:-build/release/apps/vvr/vvr}
out=${2:-docs/images}
shift $(( $# > 2 ? 2 : $# ))
mkdir -p "$out"

before=$(mktemp --suffix=.json)
trap 'rm -f "$before"' EXIT
echo '{"pipeline": {"object_field": {"reference": "first-frame"}}}' > "$before"

# name input from to
render_pair() {
    local name=$1 input=$2 from=$3 to=$4
    "$vvr" render "$input" --from "$from" --to "$to" --size 640x480 --config "$before" \
        --out "$out/$name-first-frame.png"
    "$vvr" render "$input" --from "$from" --to "$to" --size 640x480 \
        --out "$out/$name-background.png"
}

if [ $# -gt 0 ]; then
    while [ $# -gt 0 ]; do
        input=$1
        from=${2:-0}
        to=${3:-375}
        shift $(( $# >= 3 ? 3 : $# ))
        render_pair "$(basename "${input%%\?*}" | tr ':' '-' | sed 's/\.[^.]*$//')" "$input" "$from" "$to"
    done
    exit 0
fi

render_pair crowd-start synthetic:crowd-start 100 475
render_pair left-bag synthetic:left-bag 650 1025
vtest=/usr/share/doc/opencv-doc/examples/data/vtest.avi
if [ -f "$vtest" ]; then
    render_pair vtest "$vtest" 0 150  # 10 fps: the window is 150 frames
fi
