// Truncated and corrupted files (STYLE.md "Files": every truncated prefix, every corrupted
// byte). A killed writer cannot leave a prefix behind (writes are atomic), but a copy, a
// full disk or a broken transfer can: every binary format must refuse EVERY proper prefix
// of a valid file with an InputError, from the decoder and from the file reader (which
// picks binary or text by the magic bytes), and the checksummed formats must refuse every
// single corrupted byte. Never a crash, never success, never another exception type.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <unistd.h>

#include <glm/geometric.hpp>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "tests/formats/golden_values.h"
#include "tests/support/scratch_dir.h"

using namespace sylva;
namespace fs = std::filesystem;

namespace {

// A plain write (write_file_atomic syncs to disk: hundreds of prefixes would take seconds).
void put(const fs::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << p;
}

fs::path scratch(const std::string& name) {
  static const fs::path d = sylva::test::scratch_dir("truncation");
  return d / name;
}

enum class Outcome { kAccepted, kInputError, kIoError, kOther };

Outcome outcome_of(const std::function<void()>& f, std::string* message = nullptr) {
  try {
    f();
    return Outcome::kAccepted;
  } catch (const InputError& e) {
    if (message) *message = e.what();
    return Outcome::kInputError;
  } catch (const IoError& e) {
    if (message) *message = e.what();
    return Outcome::kIoError;
  } catch (const std::exception& e) {
    if (message) *message = e.what();
    return Outcome::kOther;
  }
}

// Every prefix 0 .. n-1 through `decode(bytes)` and through `read(file)`.
void expect_every_prefix_rejected(const std::string& bytes,
                                  const std::function<void(std::string_view)>& decode,
                                  const std::function<void(const fs::path&)>& read,
                                  const std::string& file_name) {
  const fs::path file = scratch(file_name);
  size_t bad = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string_view prefix = std::string_view(bytes).substr(0, n);
    std::string m;
    Outcome o = outcome_of([&] { decode(prefix); }, &m);
    if (o != Outcome::kInputError && ++bad <= 5)
      ADD_FAILURE() << "decoding the prefix of " << n << " of " << bytes.size() << " bytes: "
                    << (o == Outcome::kAccepted ? "accepted" : "not an InputError: " + m);
    put(file, prefix);
    o = outcome_of([&] { read(file); }, &m);
    if (o != Outcome::kInputError && ++bad <= 5)
      ADD_FAILURE() << "reading a file of the first " << n << " of " << bytes.size() << " bytes: "
                    << (o == Outcome::kAccepted ? "accepted" : "not an InputError: " + m);
  }
  EXPECT_EQ(bad, 0u) << "prefixes not refused with an InputError";
}

// Every byte XOR each mask must give an InputError (the trailing XXH3-64 covers every byte
// before it; a corrupted checksum no longer matches).
void expect_every_corrupted_byte_rejected(const std::string& bytes,
                                          const std::function<void(std::string_view)>& decode) {
  size_t bad = 0;
  for (size_t i = 0; i < bytes.size(); ++i)
    for (unsigned mask : {0x01u, 0x80u, 0xffu}) {
      std::string c = bytes;
      c[i] = static_cast<char>(static_cast<unsigned char>(c[i]) ^ mask);
      std::string m;
      Outcome o = outcome_of([&] { decode(c); }, &m);
      if (o != Outcome::kInputError && ++bad <= 5)
        ADD_FAILURE() << "byte " << i << " ^ " << mask << ": "
                      << (o == Outcome::kAccepted ? "accepted" : "not an InputError: " + m);
    }
  EXPECT_EQ(bad, 0u) << "corruptions not refused with an InputError";
}

}  // namespace

// ---- module string (.mods) ----------------------------------------------------------------

TEST(formats_truncation, module_string_every_prefix) {
  expect_every_prefix_rejected(
      encode_module_binary(golden::module_string_v1()),
      [](std::string_view b) { decode_module_binary(b, "t.mods"); },
      [](const fs::path& p) { read_module_file(p); }, "t.mods");
}

TEST(formats_truncation, module_string_every_corrupted_byte) {
  expect_every_corrupted_byte_rejected(encode_module_binary(golden::module_string_v1()),
                                       [](std::string_view b) { decode_module_binary(b, "c.mods"); });
}

// ---- instance list (.inst) --------------------------------------------------------------

TEST(formats_truncation, instance_list_every_prefix) {
  expect_every_prefix_rejected(
      encode_instance_binary(golden::instance_list_v1()),
      [](std::string_view b) { decode_instance_binary(b, "t.inst"); },
      [](const fs::path& p) { read_instance_file(p); }, "t.inst");
}

TEST(formats_truncation, instance_list_every_corrupted_byte) {
  expect_every_corrupted_byte_rejected(encode_instance_binary(golden::instance_list_v1()),
                                       [](std::string_view b) { decode_instance_binary(b, "c.inst"); });
}

// The text twin has counts ("instances N"): dropping whole lines is detected.
TEST(formats_truncation, instance_list_text_missing_lines) {
  const std::string t = encode_instance_text(golden::instance_list_v1());
  for (size_t n = 0; n < t.size(); ++n) {
    if (n > 0 && t[n - 1] != '\n') continue;  // line boundaries only: a cut number still parses
    EXPECT_EQ(outcome_of([&] { parse_instance_text(std::string_view(t).substr(0, n), "t.txt"); }),
              Outcome::kInputError) << "the first " << n << " bytes (whole lines) were accepted";
  }
}

// ---- mesh (.glb) ------------------------------------------------------------------------
// Version 2 as written today (quantised, meshopt streams) and the version 1 golden file
// (lossless float32, still read).

namespace {
std::string mesh_v1_bytes() {
  return read_file(fs::path(SYLVA_SOURCE_DIR) / "tests" / "data" / "mesh" / "v1.glb");
}

// A .glb has no checksum, so a corrupted byte in a value may still decode. What is
// required: an InputError or a mesh that holds what mesh_glb.h promises, never another
// exception.
// Version 2 also promises unit normals and tangents (version 1 returns them as stored).
void expect_corrupted_mesh_refused_or_consistent(const std::string& b, const char* what, bool unit) {
  size_t accepted = 0, refused = 0, bad = 0;
  for (size_t i = 0; i < b.size(); ++i)
    for (unsigned mask : {0x01u, 0x80u, 0xffu}) {
      std::string c = b;
      c[i] = static_cast<char>(static_cast<unsigned char>(c[i]) ^ mask);
      Mesh m;
      std::string msg;
      Outcome o = outcome_of([&] { m = decode_mesh_glb(c, "c.glb"); }, &msg);
      if (o == Outcome::kInputError) {
        ++refused;
        continue;
      }
      if (o != Outcome::kAccepted) {
        if (++bad <= 5) ADD_FAILURE() << what << " byte " << i << " ^ " << mask << ": " << msg;
        continue;
      }
      ++accepted;
      for (const auto& p : m.primitives) {
        const size_t n = p.positions.size();
        bool ok = (p.normals.empty() || p.normals.size() == n) &&
                  (p.tangents.empty() || p.tangents.size() == n) && (p.uvs.empty() || p.uvs.size() == n) &&
                  p.indices.size() % 3 == 0;
        for (uint32_t k : p.indices) ok = ok && k < n;
        for (const auto& v : p.positions) ok = ok && std::isfinite(v.x + v.y + v.z);
        for (const auto& v : p.normals) ok = ok && (!unit || std::abs(glm::length(v) - 1) < 1e-5f);
        for (const auto& v : p.tangents)
          ok = ok && (!unit || (std::abs(glm::length(glm::vec3(v)) - 1) < 1e-5f && std::abs(v.w) == 1));
        if (!ok && ++bad <= 5)
          ADD_FAILURE() << what << " byte " << i << " ^ " << mask << ": accepted an inconsistent primitive '"
                        << p.material << "'";
      }
    }
  EXPECT_EQ(bad, 0u);
  std::printf("mesh .glb %s: %zu corruptions refused, %zu decoded consistently\n", what, refused, accepted);
}
}  // namespace

TEST(formats_truncation, mesh_glb_every_prefix) {
  expect_every_prefix_rejected(
      encode_mesh_glb(golden::mesh_v1()), [](std::string_view b) { decode_mesh_glb(b, "t.glb"); },
      [](const fs::path& p) { read_mesh_glb(p); }, "t.glb");
}

TEST(formats_truncation, mesh_glb_v1_every_prefix) {
  expect_every_prefix_rejected(
      mesh_v1_bytes(), [](std::string_view b) { decode_mesh_glb(b, "t1.glb"); },
      [](const fs::path& p) { read_mesh_glb(p); }, "t1.glb");
}

TEST(formats_truncation, mesh_glb_every_corrupted_byte_is_refused_or_consistent) {
  expect_corrupted_mesh_refused_or_consistent(encode_mesh_glb(golden::mesh_v1()), "v2", true);
}

TEST(formats_truncation, mesh_glb_v1_every_corrupted_byte_is_refused_or_consistent) {
  expect_corrupted_mesh_refused_or_consistent(mesh_v1_bytes(), "v1", false);
}

// ---- scene (.sylvascene) ----------------------------------------------------------------
#ifdef SYLVA_HAVE_SCENE
TEST(formats_truncation, scene_every_prefix) {
  expect_every_prefix_rejected(
      scene::encode_scene_binary(golden::scene_v1()),
      [](std::string_view b) { scene::decode_scene_binary(b, "t.sylvascene"); },
      [](const fs::path& p) { scene::read_scene_file(p); }, "t.sylvascene");
}

TEST(formats_truncation, scene_every_corrupted_byte) {
  expect_every_corrupted_byte_rejected(
      scene::encode_scene_binary(golden::scene_v1()),
      [](std::string_view b) { scene::decode_scene_binary(b, "c.sylvascene"); });
}

// The text twin announces every count: dropping whole lines is detected.
TEST(formats_truncation, scene_text_missing_lines) {
  const std::string t = scene::encode_scene_text(golden::scene_v1());
  for (size_t n = 0; n < t.size(); ++n) {
    if (n > 0 && t[n - 1] != '\n') continue;
    EXPECT_EQ(outcome_of([&] { scene::parse_scene_text(std::string_view(t).substr(0, n), "t.txt"); }),
              Outcome::kInputError) << "the first " << n << " bytes (whole lines) were accepted";
  }
}
#endif

// ---- heightmap (.exr) -------------------------------------------------------------------
// OpenEXR does the parsing; an IoError or an InputError is acceptable for a prefix (the
// stage then exits 3 or 2), success or any other exception is not.
#ifdef SYLVA_HAVE_TERRAIN
TEST(formats_truncation, heightmap_exr_every_prefix) {
  const fs::path good = scratch("good.exr");
  terrain::write_heightmap_exr(good, golden::heightmap_v1());
  const std::string bytes = read_file(good);
  const fs::path file = scratch("t.exr");
  size_t input = 0, io = 0, bad = 0;
  for (size_t n = 0; n < bytes.size(); ++n) {
    put(file, std::string_view(bytes).substr(0, n));
    std::string m;
    switch (outcome_of([&] { terrain::read_heightmap_exr(file); }, &m)) {
      case Outcome::kInputError: ++input; break;
      case Outcome::kIoError: ++io; break;
      case Outcome::kAccepted:
        if (++bad <= 5) ADD_FAILURE() << "the first " << n << " of " << bytes.size() << " bytes were accepted";
        break;
      case Outcome::kOther:
        if (++bad <= 5) ADD_FAILURE() << "the first " << n << " bytes: not an Input/IoError: " << m;
        break;
    }
  }
  EXPECT_EQ(bad, 0u);
  std::printf("heightmap .exr: %zu prefixes of %zu: %zu InputError, %zu IoError\n", bytes.size(),
              bytes.size(), input, io);
}
#endif
