// Primary rays (DESIGN §2). The direction is computed in camera space and rotated to world space by
// the camera-to-world rotation columns (right, up, back), given here as three world vectors so the
// function is independent of how each language stores a 4x4.
#ifndef RTB_SHADING_CAMERA
#define RTB_SHADING_CAMERA

// Camera-space direction (x, y, -1) for pixel (i, j) and sub-pixel offset (ox, oy);
// tanHalfFov = tan(fov/2), aspect = width/height.
RTB_FN vec3r cameraSpaceDir(uint i, uint j, vec2 offset, uint width, uint height, real tanHalfFov,
                            real aspect) {
  real x = (real(2) * (real(i) + real(offset.x)) / real(width) - real(1)) * aspect * tanHalfFov;
  real y = (real(1) - real(2) * (real(j) + real(offset.y)) / real(height)) * tanHalfFov;
  return vec3r(x, y, real(-1));
}

// World direction: normalize(M * (x, y, -1, 0)), with M's first three columns right, up, back.
RTB_FN vec3r primaryDir(vec3r camDir, vec3r right, vec3r up, vec3r back) {
  return normalize(right * camDir.x + up * camDir.y + back * camDir.z);
}

#endif
