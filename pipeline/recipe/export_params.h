#pragma once
// Recipe section `export` (owned by the export stage; see its CMake folder).

#include "pipeline/core/params.h"

namespace sylva {

struct ExportParams {
  template <class V> void visit(V& /*v*/) {}
};

}  // namespace sylva
