#include "pipeline/formats/binary_io.h"

#include "pipeline/core/hash.h"
#include "sylva/version.h"

namespace sylva::bin {

void Reader::need(size_t n) const {
  if (n > data_.size() - pos_)
    fail("truncated: needs " + std::to_string(n) + " more byte(s) at offset " +
         std::to_string(pos_) + " but the file ends at " + std::to_string(data_.size()));
}

void Reader::fail(const std::string& what) const { throw InputError(SourceLoc{name_, 0, 0}, what); }

std::string Reader::str(size_t max_len) {
  uint32_t n = u32();
  if (n > max_len) fail("string of " + std::to_string(n) + " bytes at offset " +
                        std::to_string(pos_ - 4) + " is longer than the limit");
  return std::string(bytes(n));
}

void write_header(Writer& w, std::string_view magic, uint32_t version) {
  SYLVA_CHECK_EQ(magic.size(), 8u);
  w.raw(magic.data(), 8);
  w.u32(version);
  w.str(kGenerator);
}

bool has_magic(std::string_view data, std::string_view magic) {
  return data.size() >= magic.size() && data.substr(0, magic.size()) == magic;
}

Header read_header(Reader& r, std::string_view magic, std::string_view what, uint32_t newest) {
  if (r.remaining() < 8 || r.bytes(8) != magic)
    r.fail("not a " + std::string(what) + " file (wrong magic bytes)");
  Header h;
  h.version = r.u32();
  h.producer = r.str(256);
  if (h.version == 0 || h.version > newest)
    r.fail(std::string(what) + " format version " + std::to_string(h.version) + " (written by '" +
           h.producer + "') is not supported: this build (" + kGenerator + ") reads versions 1 to " +
           std::to_string(newest) + "; use a newer sylva");
  return h;
}

void append_checksum(Writer& w) {
  uint64_t h = hash64(w.data());
  w.u64(h);
}

std::string_view verify_checksum(std::string_view data, const std::string& name) {
  if (data.size() < 8)
    throw InputError(SourceLoc{name, 0, 0}, "truncated: too short to hold a checksum");
  std::string_view payload = data.substr(0, data.size() - 8);
  uint64_t stored;
  std::memcpy(&stored, data.data() + payload.size(), 8);
  if (hash64(payload) != stored)
    throw InputError(SourceLoc{name, 0, 0},
                     "checksum mismatch: the file is truncated or corrupted; regenerate it");
  return payload;
}

}  // namespace sylva::bin
