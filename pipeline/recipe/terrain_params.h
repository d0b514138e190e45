#pragma once
// Recipe section `terrain` (owned by the terrain stage; see its CMake folder).

#include "pipeline/core/params.h"

namespace sylva {

struct TerrainParams {
  template <class V> void visit(V& /*v*/) {}
};

}  // namespace sylva
