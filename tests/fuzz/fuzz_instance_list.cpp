// Fuzzes both instance-list readers (pipeline/formats/instance_list.h, binary `.inst` and the
// text twin). An accepted list must satisfy what the header promises (indices in range,
// kinds agree, attribute table complete), be writable by the same module's writers (an
// InternalError there means the reader let through what the format forbids) and round-trip
// byte for byte through both forms (bytes, not ==, so that NaN attributes compare equal).
#include <cstdint>
#include <string>

#include "pipeline/core/error.h"
#include "pipeline/formats/instance_list.h"
#include "tests/fuzz/fuzz_support.h"

using sylva::fuzz::finding;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::string_view bytes(reinterpret_cast<const char*>(data), size);
  sylva::InstanceList l;
  try {
    l = sylva::is_instance_binary(bytes) ? sylva::decode_instance_binary(bytes, "fuzz.inst")
                                         : sylva::parse_instance_text(bytes, "fuzz.inst");
  } catch (const sylva::InputError&) {
    return 0;
  }
  for (const auto& m : l.models)
    if (m.kind >= l.kinds.size()) finding("accepted a model kind out of range");
  for (const auto& in : l.instances) {
    if (in.model >= l.models.size()) finding("accepted an instance model out of range");
    if (in.kind != l.models[in.model].kind) finding("accepted an instance kind != its model's");
  }
  if (l.attributes.size() != l.instances.size() * l.attribute_names.size())
    finding("accepted an incomplete attribute table");
  try {
    const std::string b = sylva::encode_instance_binary(l);
    if (sylva::encode_instance_binary(sylva::decode_instance_binary(b, "again.inst")) != b)
      finding("binary round trip differs");
    const std::string t = sylva::encode_instance_text(l);
    if (sylva::encode_instance_text(sylva::parse_instance_text(t, "again.txt")) != t)
      finding("text round trip differs");
  } catch (const sylva::Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    finding("an accepted instance list does not round-trip through its writers");
  }
  return 0;
}
