# The dataset contract: layout names, path checks, the recipe-relative resolver, the
# recipe's content hash and the plant list format (pipeline/dataset, pipeline/formats).
sylva_add_test(dataset_tests
  SOURCES layout_test.cpp plants_csv_test.cpp resolve_test.cpp
  LIBS sylva::dataset sylva::formats sylva::recipe)
