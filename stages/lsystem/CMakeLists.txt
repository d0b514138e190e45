# sylva::lsystem: grammar compiler + parallel rewriter; sylva-lsystem: the thin executable.
add_library(sylva_lsystem STATIC
  expression.cpp
  grammar.cpp
  expand.cpp
  stage.cpp
)
add_library(sylva::lsystem ALIAS sylva_lsystem)
target_link_libraries(sylva_lsystem PUBLIC sylva::core sylva::formats sylva::recipe
                      PRIVATE sylva::warnings)

add_executable(sylva-lsystem main.cpp)
target_link_libraries(sylva-lsystem PRIVATE sylva::lsystem CLI11::CLI11 sylva::warnings)
