#include "pipeline/formats/instance_list.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/binary_io.h"
#include "sylva/version.h"

namespace sylva {

namespace {

constexpr std::string_view kMagic(kInstanceListMagic, 8);
constexpr size_t kMaxNames = 1u << 20;

bool plain_token(const std::string& s) {
  if (s.empty()) return false;
  for (char c : s)
    if (c == ' ' || c == '\t' || c == '\n' || c == '\r' || c == '\0') return false;
  return true;
}

void check_consistent(const InstanceList& l) {
  for (const auto& k : l.kinds)
    if (!plain_token(k)) throw InternalError("instance list: kind name '" + k + "' is empty or has whitespace");
  for (const auto& a : l.attribute_names)
    if (!plain_token(a)) throw InternalError("instance list: attribute name '" + a + "' is empty or has whitespace");
  for (const auto& m : l.models) {
    if (m.kind >= l.kinds.size()) throw InternalError("instance list: model kind out of range");
    if (!plain_token(m.name)) throw InternalError("instance list: model name '" + m.name + "' is empty or has whitespace");
    for (const auto& p : m.lods)
      if (!plain_token(p)) throw InternalError("instance list: path '" + p + "' is empty or has whitespace");
  }
  for (const auto& in : l.instances) {
    if (in.model >= l.models.size()) throw InternalError("instance list: model index out of range");
    if (in.kind != l.models[in.model].kind) throw InternalError("instance list: instance kind differs from its model's");
  }
  if (l.attributes.size() != l.instances.size() * l.attribute_names.size())
    throw InternalError("instance list: attribute count mismatch");
}

// Problems a reader finds in a decoded list (indices, finiteness).
template <class Fail> void validate_decoded(const InstanceList& l, Fail fail) {
  // Names are single tokens, as the writers require (the text form separates by whitespace):
  // a binary list whose names hold a tab would read back as another list.
  auto token = [&](const std::string& s, const std::string& what) {
    if (!plain_token(s)) fail(what + " '" + s + "' is empty or contains whitespace");
  };
  for (const auto& k : l.kinds) token(k, "kind name");
  for (const auto& a : l.attribute_names) token(a, "attribute name");
  for (const auto& m : l.models) {
    token(m.name, "model name");
    for (const auto& p : m.lods) token(p, "mesh path");
  }
  for (size_t k = 0; k < l.models.size(); ++k)
    if (l.models[k].kind >= l.kinds.size())
      fail("model " + std::to_string(k) + " has kind " + std::to_string(l.models[k].kind) +
           " but there are " + std::to_string(l.kinds.size()) + " kinds");
  for (size_t k = 0; k < l.instances.size(); ++k) {
    const Instance& in = l.instances[k];
    if (in.model >= l.models.size())
      fail("instance " + std::to_string(k) + " refers to model " + std::to_string(in.model) +
           " but there are " + std::to_string(l.models.size()) + " models");
    if (in.kind != l.models[in.model].kind)
      fail("instance " + std::to_string(k) + " has kind " + std::to_string(in.kind) +
           " but its model has kind " + std::to_string(l.models[in.model].kind));
    const float* f = &in.position.x;
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(f[c])) fail("instance " + std::to_string(k) + " has a non-finite position");
    for (int c = 0; c < 4; ++c)
      if (!std::isfinite(in.rotation[c])) fail("instance " + std::to_string(k) + " has a non-finite rotation");
    for (int c = 0; c < 3; ++c)
      if (!std::isfinite(in.scale[c])) fail("instance " + std::to_string(k) + " has a non-finite scale");
  }
}

}  // namespace

bool is_instance_binary(std::string_view bytes) { return bin::has_magic(bytes, kMagic); }

std::string encode_instance_binary(const InstanceList& l) {
  check_consistent(l);
  const size_t na = l.attribute_names.size();
  bin::Writer w;
  w.reserve(256 + l.instances.size() * (52 + 4 * na));
  bin::write_header(w, kMagic, kInstanceListVersion);
  w.u32(static_cast<uint32_t>(l.tile_level));
  w.u32(static_cast<uint32_t>(l.tile_i));
  w.u32(static_cast<uint32_t>(l.tile_j));
  w.u32(static_cast<uint32_t>(l.kinds.size()));
  for (const auto& k : l.kinds) w.str(k);
  w.u32(static_cast<uint32_t>(l.models.size()));
  for (const auto& m : l.models) {
    w.u16(m.kind);
    w.str(m.name);
    w.u32(static_cast<uint32_t>(m.lods.size()));
    for (const auto& p : m.lods) w.str(p);
  }
  w.u32(static_cast<uint32_t>(na));
  for (const auto& a : l.attribute_names) w.str(a);
  w.u64(l.instances.size());
  for (size_t k = 0; k < l.instances.size(); ++k) {
    const Instance& in = l.instances[k];
    w.u16(in.kind);
    w.u16(0);  // reserved flags
    w.u32(in.model);
    w.u32(in.id);
    for (int c = 0; c < 3; ++c) w.f32(in.position[c]);
    for (int c = 0; c < 4; ++c) w.f32(in.rotation[c]);
    for (int c = 0; c < 3; ++c) w.f32(in.scale[c]);
    for (size_t a = 0; a < na; ++a) w.f32(l.attributes[k * na + a]);
  }
  bin::append_checksum(w);
  return w.take();
}

InstanceList decode_instance_binary(std::string_view bytes, const std::string& name) {
  bin::Reader head(bytes, name);
  bin::read_header(head, kMagic, "instance list", kInstanceListVersion);
  std::string_view payload = bin::verify_checksum(bytes, name);
  bin::Reader r(payload, name);
  bin::read_header(r, kMagic, "instance list", kInstanceListVersion);
  InstanceList l;
  l.tile_level = static_cast<int32_t>(r.u32());
  l.tile_i = static_cast<int32_t>(r.u32());
  l.tile_j = static_cast<int32_t>(r.u32());
  auto count = [&](const char* what) {
    uint32_t n = r.u32();
    if (n > kMaxNames || n > r.remaining() / 4)
      r.fail(std::string("implausible ") + what + " count " + std::to_string(n));
    return n;
  };
  uint32_t nk = count("kind");
  for (uint32_t k = 0; k < nk; ++k) l.kinds.push_back(r.str(4096));
  uint32_t nm = count("model");
  for (uint32_t k = 0; k < nm; ++k) {
    InstanceModel m;
    m.kind = r.u16();
    m.name = r.str(4096);
    uint32_t nl = count("LOD");
    for (uint32_t q = 0; q < nl; ++q) m.lods.push_back(r.str(4096));
    l.models.push_back(std::move(m));
  }
  uint32_t na = count("attribute");
  for (uint32_t k = 0; k < na; ++k) l.attribute_names.push_back(r.str(4096));
  uint64_t n = r.u64();
  const uint64_t rec = 52 + 4ull * na;
  if (n > r.remaining() / rec)
    r.fail("instance count " + std::to_string(n) + " does not fit the file size");
  l.instances.resize(n);
  l.attributes.resize(n * na);
  for (uint64_t k = 0; k < n; ++k) {
    Instance& in = l.instances[k];
    in.kind = r.u16();
    if (uint16_t flags = r.u16(); flags != 0)
      r.fail("instance " + std::to_string(k) + " has unknown flags " + std::to_string(flags));
    in.model = r.u32();
    in.id = r.u32();
    for (int c = 0; c < 3; ++c) in.position[c] = r.f32();
    for (int c = 0; c < 4; ++c) in.rotation[c] = r.f32();
    for (int c = 0; c < 3; ++c) in.scale[c] = r.f32();
    for (uint32_t a = 0; a < na; ++a) l.attributes[k * na + a] = r.f32();
  }
  if (r.remaining() != 0) r.fail("unexpected bytes after the instances");
  validate_decoded(l, [&](const std::string& m) { r.fail(m); });
  return l;
}

// ---- text twin --------------------------------------------------------------------------

std::string encode_instance_text(const InstanceList& l) {
  check_consistent(l);
  const size_t na = l.attribute_names.size();
  std::string s;
  s.reserve(128 + l.instances.size() * (100 + 10 * na));
  s += std::string(kInstanceListTextTag) + " " + std::to_string(kInstanceListVersion) + "\n";
  s += std::string("producer ") + kGenerator + "\n";
  s += "tile " + std::to_string(l.tile_level) + " " + std::to_string(l.tile_i) + " " +
       std::to_string(l.tile_j) + "\n";
  for (const auto& k : l.kinds) s += "kind " + k + "\n";
  for (const auto& m : l.models) {
    s += "model " + std::to_string(m.kind) + " " + m.name;
    for (const auto& p : m.lods) s += " " + p;
    s += "\n";
  }
  for (const auto& a : l.attribute_names) s += "attribute " + a + "\n";
  s += "instances " + std::to_string(l.instances.size()) + "\n";
  s += "# kind model id px py pz qx qy qz qw sx sy sz";
  for (const auto& a : l.attribute_names) s += " " + a;
  s += "\n";
  for (size_t k = 0; k < l.instances.size(); ++k) {
    const Instance& in = l.instances[k];
    s += std::to_string(in.kind) + " " + std::to_string(in.model) + " " + std::to_string(in.id);
    auto f = [&](float v) { s += ' '; s += format_float(v); };
    for (int c = 0; c < 3; ++c) f(in.position[c]);
    for (int c = 0; c < 4; ++c) f(in.rotation[c]);
    for (int c = 0; c < 3; ++c) f(in.scale[c]);
    for (size_t a = 0; a < na; ++a) f(l.attributes[k * na + a]);
    s += '\n';
  }
  return s;
}

InstanceList parse_instance_text(std::string_view text, const std::string& name) {
  std::vector<std::string> lines = split(text, '\n');
  if (!lines.empty() && lines.back().empty()) lines.pop_back();
  size_t ln = 0;
  auto fail = [&](const std::string& m) -> void {
    throw InputError(SourceLoc{name, static_cast<int>(ln) + 1, 1}, m);
  };
  auto tokens = [](const std::string& line) {
    std::vector<std::string> t;
    for (auto& p : split(line, ' '))
      if (!p.empty()) t.push_back(p);
    return t;
  };
  auto to_uint = [&](const std::string& s, uint64_t max, const char* what) {
    auto v = parse_uint(s);
    if (!v || *v > max) fail(std::string("expected ") + what + ", found '" + s + "'");
    return static_cast<uint64_t>(*v);
  };
  auto to_int = [&](const std::string& s) {
    auto v = parse_int(s);
    if (!v || *v < INT32_MIN || *v > INT32_MAX) fail("expected an integer, found '" + s + "'");
    return static_cast<int32_t>(*v);
  };
  auto to_float = [&](const std::string& s) {
    auto v = parse_double(s);
    if (!v) fail("expected a number, found '" + s + "'");
    return static_cast<float>(*v);
  };
  InstanceList l;
  if (lines.empty()) fail("empty file (expected '" + std::string(kInstanceListTextTag) + " 1')");
  {
    auto t = tokens(lines[0]);
    if (t.size() != 2 || t[0] != kInstanceListTextTag)
      fail("not an instance list: the first line must be '" + std::string(kInstanceListTextTag) +
           " <version>'");
    uint64_t v = to_uint(t[1], UINT32_MAX, "a version");
    if (v < 1 || v > kInstanceListVersion)
      fail("instance list version " + std::to_string(v) + " is not supported (this build reads 1 to " +
           std::to_string(kInstanceListVersion) + ")");
  }
  uint64_t expected = 0;
  bool have_count = false;
  for (ln = 1; ln < lines.size(); ++ln) {
    const std::string& line = lines[ln];
    if (line.empty() || line[0] == '#') continue;
    auto t = tokens(line);
    if (t.empty()) continue;
    if (!have_count) {
      if (t[0] == "producer") continue;
      if (t[0] == "tile") {
        if (t.size() != 4) fail("expected 'tile <level> <i> <j>'");
        l.tile_level = to_int(t[1]);
        l.tile_i = to_int(t[2]);
        l.tile_j = to_int(t[3]);
      } else if (t[0] == "kind") {
        if (t.size() != 2) fail("expected 'kind <name>'");
        l.kinds.push_back(t[1]);
      } else if (t[0] == "model") {
        if (t.size() < 3) fail("expected 'model <kind> <name> [lod paths...]'");
        InstanceModel m;
        m.kind = static_cast<uint16_t>(to_uint(t[1], UINT16_MAX, "a kind index"));
        m.name = t[2];
        m.lods.assign(t.begin() + 3, t.end());
        l.models.push_back(std::move(m));
      } else if (t[0] == "attribute") {
        if (t.size() != 2) fail("expected 'attribute <name>'");
        l.attribute_names.push_back(t[1]);
      } else if (t[0] == "instances") {
        if (t.size() != 2) fail("expected 'instances <count>'");
        expected = to_uint(t[1], UINT32_MAX, "an instance count");
        have_count = true;
        // An instance line has 13 fields and 13 separators: never reserve more lines than
        // the text can hold (a count of 956297023 in a 300-byte file asked for 49 GB).
        l.instances.reserve(std::min<uint64_t>(expected, text.size() / 26 + 1));
      } else {
        fail("unknown line '" + t[0] + "' (expected tile, kind, model, attribute or instances)");
      }
      continue;
    }
    const size_t na = l.attribute_names.size();
    if (t.size() != 13 + na)
      fail("expected " + std::to_string(13 + na) + " fields per instance, found " +
           std::to_string(t.size()));
    Instance in;
    in.kind = static_cast<uint16_t>(to_uint(t[0], UINT16_MAX, "a kind index"));
    in.model = static_cast<uint32_t>(to_uint(t[1], UINT32_MAX, "a model index"));
    in.id = static_cast<uint32_t>(to_uint(t[2], UINT32_MAX, "an id"));
    for (int c = 0; c < 3; ++c) in.position[c] = to_float(t[3 + c]);
    for (int c = 0; c < 4; ++c) in.rotation[c] = to_float(t[6 + c]);
    for (int c = 0; c < 3; ++c) in.scale[c] = to_float(t[10 + c]);
    for (size_t a = 0; a < na; ++a) l.attributes.push_back(to_float(t[13 + a]));
    l.instances.push_back(in);
  }
  if (!have_count) fail("missing the 'instances <count>' line");
  if (l.instances.size() != expected)
    fail("the header announces " + std::to_string(expected) + " instances but " +
         std::to_string(l.instances.size()) + " follow");
  validate_decoded(l, [&](const std::string& m) { throw InputError(SourceLoc{name}, m); });
  return l;
}

void write_instance_file(const std::filesystem::path& path, const InstanceList& list,
                         InstanceFormat format) {
  write_file_atomic(path, format == InstanceFormat::kBinary ? encode_instance_binary(list)
                                                            : encode_instance_text(list));
}

InstanceList read_instance_file(const std::filesystem::path& path) {
  std::string bytes = read_file(path);
  if (is_instance_binary(bytes)) return decode_instance_binary(bytes, path.string());
  return parse_instance_text(bytes, path.string());
}

}  // namespace sylva
