#pragma once
// Recipe section `quadtree` (owned by the quadtree stage; see its CMake folder).

#include "pipeline/core/params.h"

namespace sylva {

struct QuadtreeParams {
  template <class V> void visit(V& /*v*/) {}
};

}  // namespace sylva
