# ---- sylva::dataset: the dataset layout (every file name of a dataset), the resolver of
#      recipe-relative paths and the recipe's content hash. Used by the driver and stages.
add_library(sylva_dataset STATIC
  layout.cpp
  resolve.cpp
  validate.cpp
)
add_library(sylva::dataset ALIAS sylva_dataset)
target_link_libraries(sylva_dataset PUBLIC sylva::core sylva::recipe PRIVATE sylva::warnings)
# The sky maps shipped in recipes/: the fallback when a recipe's render.hdri is not beside it.
target_compile_definitions(sylva_dataset PRIVATE SYLVA_RECIPES_DIR="${PROJECT_SOURCE_DIR}/recipes")
