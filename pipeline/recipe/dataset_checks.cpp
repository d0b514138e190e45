// Cross-field checks of the recipe section `dataset` (dataset_params.h).
#include <set>
#include <string>
#include <vector>

#include "pipeline/recipe/dataset_params.h"
#include "pipeline/recipe/recipe.h"

namespace sylva {

void check_dataset_formats(const std::vector<std::string>& formats, const SourceLoc& origin,
                           DiagnosticSink& sink) {
  const std::vector<std::string> names(kDatasetFormats.begin(), kDatasetFormats.end());
  const params::Constraint known = params::one_of(names);
  std::set<std::string> seen;
  for (size_t i = 0; i < formats.size(); ++i) {
    const std::string item = "'dataset.formats[" + std::to_string(i) + "]': ";
    const std::string why = known.violation(formats[i]);
    if (!why.empty())
      sink.error(origin, item + "unknown format '" + formats[i] + "'; expected " + why);
    else if (!seen.insert(formats[i]).second)
      sink.error(origin, item + "'" + formats[i] + "' is listed twice; list each format once");
  }
}

void check_dataset(const LoadedRecipe& lr, DiagnosticSink& sink) {
  const DatasetParams& d = lr.recipe.dataset;
  check_dataset_formats(d.formats, lr.locate("dataset.formats"), sink);
  std::vector<std::string> need;
  for (const std::string& f : d.formats)
    if (f == "colmap" || f == "nerf") need.push_back(f);
  if (!need.empty() && !lr.recipe.render.preview)
    sink.error(lr.locate("render.preview"),
               "'render.preview': dataset.formats lists " + join(need, " and ") +
                   ", whose images are the tone-mapped previews: set render.preview: true, or "
                   "remove " +
                   join(need, " and ") + " from dataset.formats");
}

}  // namespace sylva
