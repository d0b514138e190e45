#pragma once
// Gallery scenes (`sylva-render --scene gallery:LIST`): tree meshes of the mesh stage laid out
// in a grid on a flat ground, for figures such as "each species at three growth stages"
// (tests/render/gallery/make_species_gallery.sh).
//
// The list file is text, one cell per line, `#` starts a comment:
//
//   # row     column   mesh (finest LOD first; relative to this file)
//   oak       young    oak/s0_v0_lod0.glb  oak/s0_v0_lod1.glb
//   oak       old      oak/s5_v0_lod0.glb
//   "pine"    "old"    "pine dir/s9_v0_lod0.glb"
//
// Tokens are separated by blanks; a token may be double-quoted (no escapes). Rows (normally
// species) and columns (normally growth stages) are ordered by first appearance; a (row,
// column) pair appears at most once, and a grid may have holes.
//
// Layout: columns along +x, rows along +z, centred at the origin; each column is as wide and
// each row as deep as its largest tree's xz box, with one gap between neighbours for the
// whole grid (a quarter of the largest side, height included, of any tree's box, at least
// 1 m), so no two trees' bounds overlap and small trees keep the spacing of big ones. Each
// tree's xz box is centred in its cell and its lowest point put at y = 0; it is not rotated
// or scaled. Cell k (in line order) is one tree instance with instance id k (batch k + 1),
// casting shadows, with a trunk at its mesh origin. The ground (batch 0) is a flat "terrain"
// rectangle at y = 0 reaching twice the grid's larger side (at least 10 m) beyond the grid:
// far enough to fill a view of the grid, small enough for the shadow map, which is fitted to
// the scene box. Instance kTerrainIdBase. Seen from +z looking along -z (yaw 180), columns
// read left to right and rows from the back (first) to the front (last).
// sylva-render logs the trees' world box ("gallery LIST: R rows x C columns, trees x [..]
// y [..] z [..]") for scripts that frame a camera on it.
//
// Mesh names are "<row>/<column>/lod<L>"; RenderMesh::species (species-specific materials) is
// the species the mesh stage recorded in the mesh's extras, else the row label.
// Throws InputError with file:line for a malformed list, IoError / InputError from
// read_mesh_glb for a missing or malformed mesh.

#include <filesystem>

#include "stages/render/render_scene.h"

namespace sylva::render {

RenderScene make_gallery_scene(const std::filesystem::path& list_file);

}  // namespace sylva::render
