#pragma once
// Recipe section `quadtree`: the scene quadtree (sylva-quadtree) and the LOD / culling
// settings that sylva-render and sylva-export apply to it (pipeline/scene/lod.h).
//
// The tree's extent and depth are the terrain's (terrain.width, terrain.depth): the scene
// quadtree is the terrain's tile quadtree, so its leaves are exactly the leaf tiles.
// Defaults follow the reference implementation (forestgenerator.md §2.2, §6.3).

#include "pipeline/core/params.h"

namespace sylva {

struct QuadtreeParams {
  double threshold = 1.5;          // τ_d: a node stops splitting beyond τ_d × its width
  bool frustum_culling = true;     // cull nodes whose two bounding spheres leave the frustum
  double max_instances = 50e6;     // limit on tree + ground-cover instances in one scene
  // Paged scene (FORMATS.md "Scene", version 2): instances are stored in one page per node
  // of the level whose width is nearest to page_width (at most the leaves, at least the root).
  double page_width = 64;          // metres

  template <class V> void visit(V& v) {
    v.field("threshold", threshold,
            "τ_d: LOD recursion stops at a node whose centre is farther from the camera than "
            "τ_d × the node's width (0 = never split: the whole scene at the root's LOD)",
            params::at_least(0));
    v.field("frustum_culling", frustum_culling,
            "cull quadtree nodes outside the view frustum (render and export previews)");
    v.field("max_instances", max_instances,
            "limit on all instances (trees + ground cover) of the scene; beyond it "
            "sylva-quadtree stops with exit code 4",
            params::between(1, 4e9));
    v.field("page_width", page_width,
            "width of a scene page (m): instances are stored per quadtree node of the level "
            "nearest to it, which readers load only when a view needs them",
            params::greater_than(0));
  }
};

}  // namespace sylva
