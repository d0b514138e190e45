sylva_add_test(farm_tests SOURCES farm_test.cpp LIBS sylva::farm)
