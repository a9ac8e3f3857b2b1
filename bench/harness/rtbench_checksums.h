// Content checksums (FNV-1a 64, 16 hex digits) that key the harness's files: images by their pixels,
// scenes by what the engines trace.
#pragma once

#include <string>

#include "rtb/image.h"
#include "rtb/scene.h"

namespace rtb::bench {

std::string fnv1aHex(const std::string& bytes);
// FNV-1a 64 of an image's size and pixels (16 hex digits). Of the pixels, not the file's bytes: an
// EXR writer's metadata differs from one write to the next.
std::string imageChecksum(const Image& image);
// imageChecksum of the image in a file; empty when it cannot be read.
std::string fileChecksum(const std::string& path);
// FNV-1a 64 of what the engines trace (geometry, materials, lights, camera, background), so that a
// scene file or a mesh it names edited in place is another scene, and a file merely rewritten
// (whitespace, comments) is not.
std::string sceneContentHash(const FlatScene& scene);

}  // namespace rtb::bench
