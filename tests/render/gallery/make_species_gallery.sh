#!/bin/sh
# The species figure of the README (tests/render/gallery/species_stages.png): each species of
# recipes/species/ at three growth stages (young = stage 0, middle = the middle stage, old =
# the last: stage s has min_iterations + s iterations), grown with sylva-lsystem and
# sylva-mesh (seed 1, variant 0, LOD 0) and rendered by sylva-render from gallery scenes
# (`--scene gallery:LIST`, stages/render/gallery_scene.h): one 1400x780 frame per species,
# framed on its row of three trees, and one overview of all fifteen in one 5 x 3 grid,
# tiled with oiiotool (openimageio-tools) with labels. Materials: sylva-materials' procedural
# bark and leaves of each species.
# Usage: make_species_gallery.sh BUILD_DIR
set -e
bin="$(cd "${1:?build dir}" && pwd)/bin"
here=$(cd "$(dirname "$0")" && pwd)
species_dir=$(cd "$here/../../../recipes/species" && pwd)
tmp=$(mktemp -d)
trap '[ -n "$KEEP" ] || rm -rf "$tmp"' EXIT
species="aspen branching oak pine poplar"
W=1400 H=780 FOV=30                   # each frame; tiles are half size (anti-aliased)
TW=700 TH=390 TOP=30 BOTTOM=44       # a tile: title bar, frame, stage labels
sun="[-0.55,0.75,0.6]"                # from the camera's left, behind it: crowns lit, shadows behind

field() { sed -n "s/^$1: *\([0-9]*\).*/\1/p" "$species_dir/$2.yaml"; }

# ---- meshes and list files (one per species, and all of them)
for sp in $species; do
  min=$(field min_iterations "$sp") max=$(field max_iterations "$sp")
  n=$((max - min + 1))
  mkdir -p "$tmp/$sp"
  : > "$tmp/$sp.list"
  col=0
  for g in 0 $(((n - 1) / 2)) $((n - 1)); do
    "$bin/sylva-lsystem" "$species_dir/$sp.yaml" -n $((min + g)) --seed 1 --model 0 \
      -o "$tmp/$sp/s$g.mods" -q --log-level warn
    "$bin/sylva-mesh" "$species_dir/$sp.yaml" --modules "$tmp/$sp/s$g.mods" --growth-stage $g \
      --variant 0 --seed 1 -o "$tmp/$sp" -q --log-level error  # (not: clamped twig radii)
    label=$(echo "young middle old" | cut -d' ' -f$((col + 1)))
    echo "$sp $label $sp/s${g}_v0_lod0.glb" >> "$tmp/$sp.list"
    echo "$label" > "$tmp/$sp.label$col"
    echo "stage $g, $((min + g)) iterations" >> "$tmp/$sp.label$col"
    col=$((col + 1))
  done
  cat "$tmp/$sp.list" >> "$tmp/all.list"
done

# ---- the species' procedural materials (bark and leaves per species), as sylva-materials
# makes them for a dataset
{
  echo "sylva_recipe: 1"; echo "name: species-gallery"; echo "seed: 1"; echo "species:"
  for sp in $species; do echo "  - use: $species_dir/$sp.yaml"; done
} > "$tmp/materials.yaml"
"$bin/sylva-materials" --recipe "$tmp/materials.yaml" -o "$tmp/materials" -q --log-level warn

view="--materials $tmp/materials/materials.json --set render.width=$W --set render.height=$H --set render.fov=$FOV \
 --set render.sun_direction=$sun --set render.camera.mode=fixed --set render.frames=1-1"

# Renders a list with the camera that `frame` (an awk program reading the gallery's log line)
# prints on its first line; a tiny first render only logs the layout.
render() {  # list, output dir, framing awk program
  "$bin/sylva-render" --scene "gallery:$1" --set render.width=16 --set render.height=16 \
    --set render.shadow_map_size=16 --set render.ssao.enabled=false --log-level debug \
    --frames 1 -o "$tmp/probe" 2> "$tmp/layout.log" >/dev/null
  grep 'gallery .* rows x ' "$tmp/layout.log" | tr '[],' '   ' |
    awk -v fov=$FOV -v aspect="$W/$H" "$3" > "$tmp/framing"
  # shellcheck disable=SC2046
  "$bin/sylva-render" --scene "gallery:$1" $view $(sed -n 1p "$tmp/framing") -o "$2" \
    -q --log-level warn
}

# Cameras look along -z (yaw 180), so that the grid's columns (+x) read left to right and its
# rows (+z) from the top (far) to the bottom (near) of a frame.
# A row: centred, straight on, far enough that its tallest tree fits (at the row's centre
# plane) and its width fits a quarter of its depth nearer (crowns reaching towards the camera
# look wider), with margins; the frame's bottom edge a little below the ground.
row_frame='{
  x0 = $(NF-7); x1 = $(NF-6); h = $(NF-3); z0 = $(NF-1); z1 = $NF
  split(aspect, a, "/"); ar = a[1] / a[2]; t = sin(fov * 3.14159265 / 360) / cos(fov * 3.14159265 / 360)
  dv = 1.16 * h / (2 * t); dh = 1.08 * (x1 - x0) / (2 * t * ar) + (z1 - z0) / 4; d = (dv > dh ? dv : dh)
  printf "--set render.camera.start_position=[%.3f,%.3f,%.3f] --set render.camera.start_yaw=180 --set render.camera.start_pitch=0\n", (x0 + x1) / 2, d * t - 0.08 * h, (z0 + z1) / 2 + d
  printf "%.3f %.3f\n", (x0 + x1) / 2, d   # line 2: camera x and distance, for the labels
}'
# The grid: from the front and above, looking down 45 degrees; the nearest camera (over the
# aimed-at point along z) from which all eight corners of the trees' box project inside 95% of
# the frame.
grid_frame='{
  x0 = $(NF-7); x1 = $(NF-6); h = $(NF-3); z0 = $(NF-1); z1 = $NF
  split(aspect, a, "/"); ar = a[1] / a[2]; t = sin(fov * 3.14159265 / 360) / cos(fov * 3.14159265 / 360)
  p = 45 * 3.14159265 / 180; s = sin(p); c = cos(p); cx = (x0 + x1) / 2
  best = -1
  for (i = 0; i <= 40; i++) {
    tz = z0 + (z1 - z0) * i / 40
    lo = 0; hi = 10 * (x1 - x0 + z1 - z0 + h)
    for (it = 0; it < 60; it++) {
      d = (lo + hi) / 2; ok = 1
      cy = d * s; cz = tz + d * c           # camera over the aimed-at point (tz, y 0)
      for (k = 0; k < 8; k++) {
        px = (k % 2 ? x1 : x0) - cx; py = (int(k / 2) % 2 ? h : 0) - cy; pz = (int(k / 4) ? z1 : z0) - cz
        zc = -py * s - pz * c; xc = px; yc = py * c - pz * s   # forward (0,-s,-c), up (0,c,-s)
        if (zc <= 0 || xc / (zc * t * ar) > 0.95 || xc / (zc * t * ar) < -0.95 || yc / (zc * t) > 0.95 || yc / (zc * t) < -0.95) ok = 0
      }
      if (ok) hi = d; else lo = d
    }
    if (best < 0 || hi < best) { best = hi; btz = tz }
  }
  printf "--set render.camera.start_position=[%.3f,%.3f,%.3f] --set render.camera.start_yaw=180 --set render.camera.start_pitch=-45\n", cx, best * s, btz + best * c
}'

# A white tile: the title centred in the top bar, the frame (half size) below it, labels.
tile() {  # frame png, title, output, [more oiiotool arguments: the labels]...
  png=$1 title=$2 out=$3
  shift 3
  # --paste puts the first image (the frame) onto the second (the white tile)
  oiiotool "$png" --resize ${TW}x$TH --pattern constant:color=1,1,1 ${TW}x$((TOP + TH + BOTTOM)) 3 \
    --text:x=$((TW / 2)):y=$((TOP - 8)):size=20:color=0.1,0.1,0.1:xalign=center:font=DejaVuSans-Bold "$title" \
    "$@" --paste +0+$TOP -o "$out"
}

tiles=""
for sp in $species; do
  render "$tmp/$sp.list" "$tmp/out_$sp" "$row_frame"
  camx=$(sed -n 2p "$tmp/framing" | cut -d' ' -f1) dist=$(sed -n 2p "$tmp/framing" | cut -d' ' -f2)
  # stage labels centred under each tree: its box centre projected (f = (H/2) / tan(fov/2))
  k=0
  for xc in $(grep 'gallery cell' "$tmp/layout.log" | tr '[],' '   ' | awk '{print ($(NF-6) + $(NF-5)) / 2}'); do
    px=$(awk -v xc="$xc" -v cx="$camx" -v d="$dist" -v fov=$FOV -v w=$TW -v h=$TH \
      'BEGIN { t = sin(fov * 3.14159265 / 360) / cos(fov * 3.14159265 / 360); printf "%d", w / 2 + (h / 2) / t * (xc - cx) / d }')
    {
      echo "--text:x=$px:y=$((TOP + TH + 19)):size=16:color=0.1,0.1,0.1:xalign=center:font=DejaVuSans-Bold"
      sed -n 1p "$tmp/$sp.label$k"
      echo "--text:x=$px:y=$((TOP + TH + 37)):size=13:color=0.25,0.25,0.25:xalign=center:font=DejaVuSans"
      sed -n 2p "$tmp/$sp.label$k"
    } >> "$tmp/$sp.args"
    k=$((k + 1))
  done
  # the labels as arguments (they contain blanks: one per line)
  old_ifs=$IFS
  IFS='
'
  # shellcheck disable=SC2046
  tile "$tmp/out_$sp/frame.0001.png" "$sp" "$tmp/tile_$sp.png" $(cat "$tmp/$sp.args")
  IFS=$old_ifs
  tiles="$tiles $tmp/tile_$sp.png"
done
render "$tmp/all.list" "$tmp/out_all" "$grid_frame"
tile "$tmp/out_all/frame.0001.png" "one gallery scene: rows = species, columns = stages" "$tmp/tile_all.png" \
  "--text:x=$((TW / 2)):y=$((TOP + TH + 19)):size=14:color=0.25,0.25,0.25:xalign=center:font=DejaVuSans" \
  "back to front: aspen, branching, oak, pine, poplar" \
  "--text:x=$((TW / 2)):y=$((TOP + TH + 37)):size=14:color=0.25,0.25,0.25:xalign=center:font=DejaVuSans" \
  "left to right: young, middle, old"
# shellcheck disable=SC2086
oiiotool $tiles "$tmp/tile_all.png" --mosaic 3x2 -d uint8 -o "$here/species_stages.png"
echo "wrote $here/species_stages.png"
