#pragma once
// A structural check of an OpenEXR file's header, made before OpenEXR (or OpenImageIO) opens
// the file. OpenEXR 3.1 (Debian 12) allocates what an attribute claims to be its size before
// it checks that the file holds that many bytes: a few corrupted header bytes make it ask for
// gigabytes (found by fuzz_heightmap_exr). The check walks the attributes of a single-part
// header (name, type, int32 size, value) and refuses any size beyond the end of the file,
// and a data window whose pixels the file cannot hold (kMaxExrSide, kMaxExrCompression).

#include <cstddef>
#include <cstdint>
#include <filesystem>

namespace sylva {

// Largest header accepted (a Sylva heightmap's is under 1 KiB; camera metadata a few KiB).
inline constexpr size_t kMaxExrHeaderBytes = 1 << 20;
// Largest data window side accepted (pixels).
inline constexpr int64_t kMaxExrSide = 1 << 17;
// The pixels' bytes (Σ channels, sampling counted) may be at most this multiple of the file
// size. No lossless EXR codec compresses more (deflate: 1032:1, PXR24's 24-bit floats then
// deflate: 1376:1); only a near-constant DWAA/DWAB image could, and is refused.
inline constexpr double kMaxExrCompression = 1500;

// Throws InputError naming `file` when its header is not a well-formed single-part
// scanline or tiled header whose every attribute lies inside the file; IoError when it
// cannot be read. Does nothing for files that do not start with the EXR magic number
// (the caller's library reports those).
void check_exr_header(const std::filesystem::path& file);

}  // namespace sylva
