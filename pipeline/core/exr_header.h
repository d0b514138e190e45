#pragma once
// A structural check of an OpenEXR file's header, made before OpenEXR (or OpenImageIO) opens
// the file. OpenEXR 3.1 (Debian 12) allocates what an attribute claims to be its size before
// it checks that the file holds that many bytes: a few corrupted header bytes make it ask for
// gigabytes (found by fuzz_heightmap_exr). The check walks the attributes of a single-part
// header (name, type, int32 size, value) and refuses any size beyond the end of the file.

#include <filesystem>

namespace sylva {

// Largest header accepted (a Sylva heightmap's is under 1 KiB; camera metadata a few KiB).
inline constexpr size_t kMaxExrHeaderBytes = 1 << 20;

// Throws InputError naming `file` when its header is not a well-formed single-part
// scanline or tiled header whose every attribute lies inside the file; IoError when it
// cannot be read. Does nothing for files that do not start with the EXR magic number
// (the caller's library reports those).
void check_exr_header(const std::filesystem::path& file);

}  // namespace sylva
