# One folder per stage: a stage library (sylva::<stage>) and a thin executable.
# A stage links sylva::core/formats/recipe, never another stage.
foreach(stage lsystem mesh terrain ecosystem quadtree materials render export dataset)
  sylva_area_enabled(${stage} _on)
  if(_on AND EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${stage}/CMakeLists.txt)
    add_subdirectory(${stage})
  endif()
endforeach()
