// Fuzzes both module-string readers (text and binary, pipeline/formats/module_string.h):
// anything accepted must round-trip exactly through both forms.
#include <cstdint>
#include <cstdlib>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/module_string.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  try {
    sylva::ModuleString s = sylva::is_module_binary(bytes)
                                ? sylva::decode_module_binary(bytes, "fuzz")
                                : sylva::parse_module_text(bytes, "fuzz");
    if (sylva::decode_module_binary(sylva::encode_module_binary(s), "again") != s) std::abort();
    sylva::ModuleString t = sylva::parse_module_text(sylva::to_text(s), "again");
    // Text round-trips exactly except for NaN payloads (NaN != NaN).
    if (sylva::to_text(t) != sylva::to_text(s)) std::abort();
  } catch (const sylva::InputError&) {
  }
  return 0;
}
