// The one translation unit that compiles tinygltf (Debian's libtinygltf-dev header) into
// Sylva, instead of linking Debian's libtinygltf.so.
//
// Why: Debian's libdraco.so.7 exports the symbols of the tinygltf it bundles for its glTF
// transcoder — another tinygltf version, whose TinyGLTF and Model have other layouts. A
// binary that links both (sylva-export, the export tests) bound its tinygltf calls to
// whichever library the loader saw first (libdraco), which then read and wrote our objects
// with its layout: heap corruption in ~TinyGLTF ("free(): invalid size"). Definitions in the
// executable itself are used by the executable's own calls whatever shared libraries load.
//
// Images are never decoded (mesh files hold no images; sylva-export writes its textures
// itself): TINYGLTF_NO_STB_IMAGE* and TINYGLTF_NO_EXTERNAL_IMAGE come from the sylva::tinygltf
// target, so every file that includes the header sees the same class.
#define TINYGLTF_IMPLEMENTATION
#include <tiny_gltf.h>
