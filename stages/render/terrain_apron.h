#pragma once
// Ground beyond the terrain's edge, for the renderer only.
//
// The terrain stage meshes a finite square; past its edge the world ends, and a camera that
// looks towards it through the trees frames sky below the horizon (class sky, depth +inf
// in the ground truth). The apron is a ring of ground around the square out to `reach`
// metres: it starts just under the terrain's edge (hidden below the tiles and their
// skirts), continues the edge's heights outwards and eases them to their mean over
// `ease` metres, so that the edge reads as the end of the forest, not of the world.
// It is drawn as terrain (class terrain, the terrain material), casts no shadow, and is
// not part of the exported forest.
#include "pipeline/formats/mesh_glb.h"
#include "stages/render/render_scene.h"

namespace sylva::render {

// Texture coordinates of the terrain tiles as a function of world x and z (they are linear:
// u = u_per_x·x + u0, v = v_per_z·z + v0), so the apron continues the ground texture.
struct GroundUv {
  double u_per_x = 1, u0 = 0, v_per_z = 1, v0 = 0;
};
// The mapping of one terrain tile primitive (its two vertices farthest apart in x and in z).
GroundUv ground_uv_of(const MeshPrimitive& tile);

// The instance id of the apron in the EXR `instanceId` channel: the last id of the terrain
// range (render_scene.h), which no tile reaches.
inline constexpr uint32_t kTerrainApronId = kCoverIdBase - 1;

// The apron around `ground` (which must have at least 2 × 2 samples), material "terrain".
Mesh make_terrain_apron(const Heightfield& ground, const GroundUv& uv, double reach = 400,
                        double ease = 60);

}  // namespace sylva::render
