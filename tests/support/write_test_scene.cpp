// sylva_test_scene NAME DIR [SEED]: writes a test scene as a real dataset into DIR (the scene
// file DIR/quadtree/scene.sylvascene and its meshes; the demo forests also DIR/materials/),
// for scripts, client checks and benchmarks that run the stage executables on it. Prints the
// scene file. Not a stage: a helper of the tests (render_scenes.h, demo_forest.h).
//
//   NAME: plane | trunk | corner | leaf | leaf-shadowed | forest | forest-small
//         | demo | demo-tiny (sylva-export's synthetic forest with textures)
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <string>

#include "tests/support/render_scenes.h"
#ifdef SYLVA_TEST_DEMO
#include "tests/support/demo_forest.h"
#endif

int main(int argc, char** argv) {
  if (argc < 3 || argc > 4) {
    std::fprintf(stderr,
                 "usage: sylva_test_scene NAME DIR [SEED]\n"
                 "  NAME: plane | trunk | corner | leaf | leaf-shadowed | forest | forest-small"
#ifdef SYLVA_TEST_DEMO
                 " | demo | demo-tiny"
#endif
                 "\n");
    return 2;
  }
  const std::string name = argv[1];
  const std::filesystem::path dir = argv[2];
  const uint64_t seed = argc == 4 ? std::strtoull(argv[3], nullptr, 10) : 1;
  try {
    std::filesystem::path file;
#ifdef SYLVA_TEST_DEMO
    if (name == "demo" || name == "demo-tiny") {
      sylva::test::DemoSpec spec = name == "demo" ? sylva::test::default_demo() : sylva::test::tiny_demo();
      spec.seed = seed;
      file = sylva::test::write_demo_dataset(spec, dir);
    } else
#endif
      file = sylva::test::write_scene_dataset(sylva::test::named_scene(name, seed), dir);
    std::printf("%s\n", file.string().c_str());
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "sylva_test_scene: %s\n", e.what());
    return 2;
  }
}
