// What the engines' tests share: one build-and-render call, the timing contract of
// Engine::render (rtb/render.h), and the square at the coordinate limit that every engine must
// draw alike.
#pragma once

#include <gtest/gtest.h>

#include <chrono>
#include <cstddef>

#include "rtb/host.h"
#include "rtb/render.h"
#include "rtb/scene.h"

namespace rtb {

// Builds `flat` in `engine` and renders it without a progress callback.
inline RenderResult renderWith(Engine& engine, const FlatScene& flat, const RenderSettings& s) {
  engine.build(flat);
  return engine.render(s, {});
}

// The tracing (renderSeconds) lies within the render() call's wall time, and the build is timed
// apart (wallSeconds itself is Engine::render's own timer, at most the call by construction).
inline void expectWallSecondsCoverTheRenderCallAndNotTheBuild(Engine& engine, const FlatScene& flat) {
  engine.build(flat);
  RenderSettings st;
  st.width = 2, st.height = 1, st.maxDepth = 0;
  for (int k = 0; k < 3; ++k) {
    const RenderResult r = engine.render(st, {});
    EXPECT_GT(r.buildSeconds, 0.0);
    EXPECT_GE(r.wallSeconds, r.renderSeconds);
  }
}

// A square with its corners at +-scale, seen from z = scale with no lights: the square is black
// and the background white, so a pixel says only "hit or not" (a light would add shadow acne: the
// fixed bias is below float's spacing at such scales). Not validated: past kMaxCoordinate
// validateScene refuses it.
inline Scene squareAtScale(float scale) {
  Scene s;
  Mesh m;
  const float L = scale;
  m.positions = {{-L, -L, -L}, {L, -L, -L}, {L, L, -L}, {-L, L, -L}};
  m.indices = {0, 1, 2, 0, 2, 3};
  s.meshes.push_back(m);
  s.materials.push_back(Material{});
  s.background = glm::vec3(1);
  s.camera.cameraToWorld = glm::mat4(1.0f);
  s.camera.cameraToWorld[3] = glm::vec4(0, 0, L, 1);
  s.camera.fovDeg = 60;
  return s;
}

// The pixels of a squareAtScale render that hit the square (black).
inline std::size_t squarePixels(const Image& image) {
  std::size_t n = 0;
  for (std::size_t k = 0; k < image.pixelCount(); ++k) n += image.rgb[3 * k] == 0;
  return n;
}

}  // namespace rtb
