#pragma once
// Recipe section `render` (owned by the render stage; see its CMake folder).

#include "pipeline/core/params.h"

namespace sylva {

struct RenderParams {
  template <class V> void visit(V& /*v*/) {}
};

}  // namespace sylva
