// The shared-source prelude: the types and helpers that let the contract math in common/shading/
// compile unchanged as GLSL (shaders) and as C++ with GLM (CPU engines, float and double).
//
// C++ includes these files through rtb/shading.h, once per precision, inside a namespace that has
// already defined: real, vec2r, vec3r, realbits (int of the same width as real), RTB_FN, RTB_FN_HIT,
// RTB_IN(T) (a parameter read only: by value in GLSL, by const reference in C++), ShadingMaterial
// (the struct a hit's material is read from: rtb::Material, GpuMaterial in GLSL) and the helpers
// realToBits/bitsToReal. GLSL gets the same names from the block below and host_device.h.
#ifndef RTB_SHADING_PRELUDE
#define RTB_SHADING_PRELUDE

#ifndef __cplusplus
#define RTB_FN
#define RTB_FN_HIT
#define RTB_IN(T) T
#define real float
#define vec2r vec2
#define vec3r vec3
#define realbits int
#define realToBits floatBitsToInt
#define bitsToReal intBitsToFloat
#endif

// Pi for both languages, written once; real(kPi) rounds it once to the working precision.
#ifdef __cplusplus
inline constexpr double kPi = 3.14159265358979323846;
#else
#define kPi 3.14159265358979323846
#endif

#endif
