#include <gtest/gtest.h>

#include "pipeline/core/error.h"
#include "pipeline/formats/module_string.h"

using namespace sylva;

static ModuleString sample() {
  ModuleString s;
  s.push('B', {0});
  s.push('[');
  s.push('+', {22.5});
  s.push('F', {0.1 + 0.2, -1e-300});
  s.push(']');
  s.push('A', {2, 1});
  return s;
}

TEST(module_string, text_form) {
  EXPECT_EQ(to_text(sample()), "B(0)[+(22.5)F(0.30000000000000004,-1e-300)]A(2,1)");
  EXPECT_EQ(parse_module_text(to_text(sample()), "t"), sample());
}

TEST(module_string, binary_round_trip) {
  ModuleString s = sample();
  std::string b = encode_module_binary(s);
  EXPECT_TRUE(is_module_binary(b));
  EXPECT_EQ(decode_module_binary(b, "b"), s);
  EXPECT_EQ(decode_module_binary(encode_module_binary(ModuleString{}), "e"), ModuleString{});
}

TEST(module_string, every_truncated_prefix_is_rejected) {
  std::string b = encode_module_binary(sample());
  for (size_t n = 0; n < b.size(); ++n)
    EXPECT_THROW(decode_module_binary(std::string_view(b).substr(0, n), "t"), InputError) << n;
}

TEST(module_string, every_corrupted_byte_is_rejected) {
  std::string b = encode_module_binary(sample());
  for (size_t i = 0; i < b.size(); ++i) {
    std::string c = b;
    c[i] = static_cast<char>(c[i] ^ 0x5a);
    EXPECT_THROW(decode_module_binary(c, "c"), InputError) << i;
  }
}

TEST(module_string, unknown_version_names_both_numbers) {
  std::string b = encode_module_binary(sample());
  b[8] = 9;  // version field
  try {
    decode_module_binary(b, "v.mods");
    FAIL();
  } catch (const InputError& e) {
    std::string m = e.what();
    EXPECT_NE(m.find("version 9"), std::string::npos) << m;
    EXPECT_NE(m.find("versions 1 to 1"), std::string::npos) << m;
  }
}

TEST(module_string, text_errors_have_columns) {
  try {
    parse_module_text("AB(1,x)", "s.txt");
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.diagnostics()[0].loc.column, 6);
  }
  EXPECT_THROW(parse_module_text("F(1", "s"), InputError);
  EXPECT_THROW(parse_module_text("F(1)#", "s"), InputError);
}
