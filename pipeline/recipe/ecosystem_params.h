#pragma once
// Recipe section `ecosystem` (owned by the ecosystem stage; see its CMake folder).

#include "pipeline/core/params.h"

namespace sylva {

struct EcosystemParams {
  template <class V> void visit(V& /*v*/) {}
};

}  // namespace sylva
