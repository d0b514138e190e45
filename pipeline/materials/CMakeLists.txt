# ---- sylva::materials: procedural textures (bark, leaves + HL2 translucency maps, cards,
#      ground, rock), the material set (materials.json), and skies (sun from an HDRI,
#      solar position, Preetham daylight). Shared by the render and export stages.
add_library(sylva_materials STATIC
  image.cpp
  noise.cpp
  bark.cpp
  leaf.cpp
  cards.cpp
  sky.cpp
  material_set.cpp
)
add_library(sylva::materials ALIAS sylva_materials)
target_link_libraries(sylva_materials
  PUBLIC sylva::core sylva::dataset glm::glm TBB::tbb
  PRIVATE OpenImageIO::OpenImageIO nlohmann_json::nlohmann_json sylva::warnings)
# Bitwise-reproducible texels on every machine: never fuse a*b+c into an FMA.
target_compile_options(sylva_materials PRIVATE -ffp-contract=off)
