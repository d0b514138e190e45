// Numbers a reader narrows: a value beyond the field's type is refused, never wrapped into
// a valid-looking one (found by fuzz_sizes_table; tests/fuzz/regressions/).
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>

#include <unistd.h>

#include <nlohmann/json.hpp>

#include "pipeline/core/error.h"
#include "pipeline/formats/instance_list.h"
#include "pipeline/formats/mesh_glb.h"
#include "pipeline/formats/sizes_table.h"
#include "tests/formats/golden_values.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;

namespace {
const std::string kSizesHeader =
    "growth_stage,iterations,trunk_radius,trunk_height,canopy_radius,canopy_bottom,canopy_top,height\n";
}

TEST(formats_limits, sizes_table_stage_beyond_int_is_refused) {
  // 2^32 would wrap to growth stage 0.
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "4294967296,5,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "0,4294967301,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
  // INT32_MAX then its successor: no signed overflow while checking that stages are consecutive.
  EXPECT_THROW(decode_sizes_csv(kSizesHeader + "2147483647,5,0.05,0.75,0.6,0.75,2.5,2.6\n"
                                               "0,5,0.05,0.75,0.6,0.75,2.5,2.6\n", "s.csv", "oak"),
               InputError);
}

// A count the text cannot hold: "instances 956297023" in a few hundred bytes made the text
// reader reserve 49 GB (fuzz_instance_list soak). It is refused as a count mismatch, having
// reserved at most what the text could hold.
TEST(formats_limits, instance_text_count_beyond_the_text_is_refused_without_reserving_it) {
  const std::string text =
      "sylva-instances 1\nproducer sylva 0.1.0\ntile 0 0 0\nkind billboard\n"
      "model 0 grass g.glb\ninstances 956297023\n"
      "0 0 1073741824 -4.5 0.25 2.75 0 0.6 0 0.8 0.7 0.7 0.7\n";
  try {
    parse_instance_text(text, "i.inst.txt");
    ADD_FAILURE() << "accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("announces 956297023 instances but 1 follow"), std::string::npos) << e.what();
  }
}

// A Sylva mesh is self-contained (FORMATS.md: lossless .glb, buffer in the GLB's BIN chunk).
// A buffer (or image) URI naming a file outside it must be refused, not read: a dataset's
// mesh would otherwise make a stage read any file of the machine, or block forever on a FIFO.
TEST(formats_limits, mesh_glb_external_buffer_uri_is_refused) {
  const std::string glb = encode_mesh_glb(golden::mesh_v1());
  uint32_t json_len = 0, bin_len = 0;
  std::memcpy(&json_len, glb.data() + 12, 4);
  std::memcpy(&bin_len, glb.data() + 20 + json_len, 4);
  const std::string bin = glb.substr(28 + json_len, bin_len);
  const auto dir = sylva::test::scratch_dir("limits");
  const auto external = dir / "outside.bin";
  std::ofstream(external, std::ios::binary).write(bin.data(), static_cast<std::streamsize>(bin.size()));
  // The same mesh with its buffer moved out of the file, into `external`.
  nlohmann::json j = nlohmann::json::parse(glb.substr(20, json_len));
  j["buffers"] = nlohmann::json::array({{{"byteLength", bin.size()}, {"uri", external.string()}}});
  std::string js = j.dump();
  while (js.size() % 4) js += ' ';
  std::string out(12, '\0');
  auto put32 = [&](uint32_t v, size_t at) { std::memcpy(out.data() + at, &v, 4); };
  put32(0x46546C67, 0), put32(2, 4);
  out += std::string(8, '\0');
  put32(static_cast<uint32_t>(js.size()), 12), put32(0x4E4F534A, 16);
  out += js;
  put32(static_cast<uint32_t>(out.size()), 8);
  EXPECT_THROW(decode_mesh_glb(out, "external.glb"), InputError);
}

// A mesh without geometry (every primitive empty) and without extras is written as a glTF
// whose scene is `null`, which tinygltf refuses: write_mesh_glb must write what read_mesh_glb
// reads (found by fuzz_mesh_glb; fails until encode_mesh_glb leaves the empty scene out).
TEST(formats_limits, mesh_glb_without_geometry_round_trips) {
  Mesh empty;
  empty.name = "empty";
  EXPECT_NO_THROW(decode_mesh_glb(encode_mesh_glb(empty), "empty.glb"));
  MeshPrimitive p;
  p.material = "bark";
  empty.primitives.push_back(p);
  EXPECT_NO_THROW(decode_mesh_glb(encode_mesh_glb(empty), "empty_primitive.glb"));
}
