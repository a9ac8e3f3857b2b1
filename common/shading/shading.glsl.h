// The per-precision files of the shared shading source, in dependency order. GLSL includes this
// once (after prelude.glsl.h and pcg.glsl.h); C++ once per precision namespace (rtb/shading.h), so
// there it re-arms the files' include guards.
#if defined(__cplusplus) || !defined(RTB_SHADING_ALL)
#define RTB_SHADING_ALL
#ifdef __cplusplus
#undef RTB_SHADING_CAMERA
#undef RTB_SHADING_MATERIAL
#undef RTB_SHADING_OPTICS
#undef RTB_SHADING_SURFACE
#undef RTB_SHADING_LIGHTS
#undef RTB_SHADING_SPECULAR
#undef RTB_SHADING_SCATTER
#endif
#include "camera.glsl.h"
#include "material.glsl.h"
#include "optics.glsl.h"
#include "surface.glsl.h"
#include "lights.glsl.h"
#include "specular.glsl.h"
#include "scatter.glsl.h"
#endif
