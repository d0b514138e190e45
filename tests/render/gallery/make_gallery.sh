#!/bin/sh
# Before/after images of the lighting effects (issue 9) on a small forest view: every
# effect off ("off"), then each one alone on. Usage: make_gallery.sh BUILD_DIR
# Writes <effect>_off.png / <effect>_on.png here (tone-mapped previews, 480x270).
set -e
bin="${1:?build dir}/bin/sylva-render"
here=$(cd "$(dirname "$0")" && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
# the small synthetic forest of the tests (tests/support/render_scenes.h) as a real scene
"$1/bin/sylva_test_scene" forest-small "$tmp/scene" 1 >/dev/null
view="--scene $tmp/scene/quadtree/scene.sylvascene --set render.width=480 --set render.height=270 \
 --set render.camera.mode=fixed --set render.camera.start_position=[-9,1.2,-9] \
 --set render.camera.start_yaw=40 --set render.camera.start_pitch=12 \
 --set render.sun_direction=[0.45,0.35,0.8]"
off="--set render.ssao.enabled=false --set render.translucency.enabled=false --set render.scattering.enabled=false"
shot() {  # name, extra --set
  "$bin" $view $off $2 -o "$tmp/$1" >/dev/null 2>&1
  cp "$tmp/$1/frame.0001.png" "$here/$1.png"
}
shot off ""
shot ssao_on "--set render.ssao.enabled=true"
shot translucency_on "--set render.translucency.enabled=true"
shot scattering_on "--set render.scattering.enabled=true"
shot all_on "--set render.ssao.enabled=true --set render.translucency.enabled=true --set render.scattering.enabled=true"
