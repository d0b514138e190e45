// The instance list format (pipeline/formats/instance_list.h): round trips, rejection of
// truncated / corrupted / future files, text twin errors.
#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/formats/instance_list.h"

using namespace sylva;

namespace {
InstanceList sample() {
  InstanceList l;
  l.tile_level = 4, l.tile_i = 3, l.tile_j = 11;
  l.kinds = {"billboard", "tree"};
  l.models = {{0, "grass", {"ground_cover/grass_lod0.glb", "ground_cover/grass_lod1.glb"}},
              {1, "oak_s3_v1", {"mesh/oak/s3_v1_lod0.glb"}}};
  l.attribute_names = {"age", "viability"};
  for (uint32_t k = 0; k < 5; ++k) {
    Instance in;
    in.kind = k % 2 ? 1 : 0;
    in.model = k % 2;
    in.id = 1000 + k;
    in.position = {0.1f * k, -1.0f / 3.0f, 1e-7f * k};
    in.rotation = {0.0f, 0.38268343f, 0.0f, 0.9238795f};
    in.scale = {0.7f, 0.7f + k, 1.25f};
    l.instances.push_back(in);
    l.attributes.push_back(static_cast<float>(k));
    l.attributes.push_back(0.5f / (k + 1));
  }
  return l;
}
}  // namespace

TEST(terrain_instance_list, binary_and_text_round_trip_exactly) {
  InstanceList l = sample();
  std::string bin = encode_instance_binary(l);
  EXPECT_TRUE(is_instance_binary(bin));
  EXPECT_EQ(decode_instance_binary(bin, "a.inst"), l);
  std::string text = encode_instance_text(l);
  EXPECT_EQ(text.rfind("sylva-instances 1\n", 0), 0u);
  EXPECT_EQ(parse_instance_text(text, "a.inst"), l);
  EXPECT_EQ(encode_instance_binary(parse_instance_text(text, "a.inst")), bin);
  // 52 bytes per record + 4 per attribute.
  InstanceList empty = l;
  empty.instances.clear();
  empty.attributes.clear();
  EXPECT_EQ(bin.size() - encode_instance_binary(empty).size(), 5u * (52 + 8));
}

TEST(terrain_instance_list, every_truncation_and_corruption_is_rejected) {
  std::string bin = encode_instance_binary(sample());
  for (size_t n = 0; n < bin.size(); ++n)
    EXPECT_THROW(decode_instance_binary(bin.substr(0, n), "t.inst"), InputError) << n;
  for (size_t k = 0; k < bin.size(); k += 3) {
    std::string bad = bin;
    bad[k] = static_cast<char>(bad[k] ^ 0x5a);
    EXPECT_THROW(decode_instance_binary(bad, "c.inst"), InputError) << k;
  }
}

TEST(terrain_instance_list, future_version_named_in_the_message) {
  std::string bin = encode_instance_binary(sample());
  bin[8] = 9;  // version field
  try {
    decode_instance_binary(bin, "v.inst");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("9"), std::string::npos) << m;
    EXPECT_NE(m.find("1"), std::string::npos) << m;
  }
  std::string text = encode_instance_text(sample());
  text.replace(0, 17, "sylva-instances 7");
  EXPECT_THROW(parse_instance_text(text, "v.txt"), InputError);
}

TEST(terrain_instance_list, text_errors_name_the_line) {
  std::string text = encode_instance_text(sample());
  auto pos = text.find("\n1 1 1001 ");
  ASSERT_NE(pos, std::string::npos);
  std::string bad = text;
  bad.replace(pos + 1, 1, "7");  // kind 7 does not exist
  EXPECT_THROW(parse_instance_text(bad, "k.txt"), InputError);
  bad = text;
  bad.replace(pos + 10, 3, "abc");
  try {
    parse_instance_text(bad, "n.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("n.txt:"), std::string::npos) << e.what();
  }
  bad = text.substr(0, text.size() - 30);  // cut the last record
  EXPECT_THROW(parse_instance_text(bad, "cut.txt"), InputError);
}

TEST(terrain_instance_list, inconsistent_lists_are_producer_bugs) {
  InstanceList l = sample();
  l.instances[0].model = 9;
  EXPECT_THROW(encode_instance_binary(l), InternalError);
  l = sample();
  l.models[0].name = "has space";
  EXPECT_THROW(encode_instance_text(l), InternalError);
}
