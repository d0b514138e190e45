#pragma once
// The plant mask the ecosystem needs (sizes_table.h), measured from a skeleton without
// building a mesh: trunk cylinder (radius of the base cross-section, height of the bare
// trunk up to the first side branch or sub-model) and canopy cylinder (largest horizontal
// distance of any branch surface or sub-model corner from the trunk axis x = z = 0; lower
// and upper height of the sub-models, or of the side branches when there are none).
// Metres (species scale applied), after the species' ground rotation.

#include "pipeline/formats/sizes_table.h"
#include "pipeline/recipe/species_params.h"
#include "stages/mesh/turtle.h"

namespace sylva::mesh {

// One model's measurements (growth_stage and iterations left 0).
GrowthStageSize measure(const Skeleton& skel, const SpeciesGeometry& g, double scale);

// Mean of several variants' measurements.
GrowthStageSize average(const std::vector<GrowthStageSize>& variants);

}  // namespace sylva::mesh
