// Where an image came from, written into the files that can hold it (EXR header attributes, PNG
// text chunks; rtb/image.h): engine, device, scene, render settings, times, rays, commit.
#pragma once

#include <string>
#include <vector>

#include "rtb/image.h"
#include "rtb/render.h"

namespace rtb {

// The commit this library was built from ("-dirty" when the tree differed, "unknown" outside git).
std::string builtFromCommit();

// The attributes of one render, named "rtb:<field>" (plus OpenImageIO's "Software" and "DateTime").
// `program` is the tool that rendered it ("rt-naive", "rtbench").
std::vector<ImageAttribute> renderProvenance(const std::string& program, const std::string& sceneSpec,
                                             const RenderSettings& settings, const RenderResult& result,
                                             float minWeight = 0.0f);

}  // namespace rtb
