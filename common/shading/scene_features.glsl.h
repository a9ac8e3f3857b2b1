// The scene features an engine compiles out when a scene lacks them (DESIGN §4, "model only what
// a scene requires"), listed once for C++ and GLSL as X(Name, id, test): id is the feature's
// Vulkan specialization-constant id (and its CPU variant bit, 1 << id), test its value read from
// an rtb::SceneFeatures f. The CPU integrator has template variants only for the first group:
// it runs the lights and stripes code as plain runtime branches, since no CPU scene drops it.
#ifndef RTB_SHADING_SCENE_FEATURES
#define RTB_SHADING_SCENE_FEATURES

#define RTB_CPU_VARIANT_FEATURES(X) X(Mirror, 0, f.mirror) X(Dielectric, 1, f.dielectric) X(Conductor, 5, f.conductor)
#define RTB_GPU_ONLY_FEATURES(X) X(Lights, 2, f.lights()) X(PointLight, 3, f.pointLight) X(Stripes, 4, f.stripes)
#define RTB_SCENE_FEATURES(X) RTB_CPU_VARIANT_FEATURES(X) RTB_GPU_ONLY_FEATURES(X)

// The material types, X(Name, id, json name): rtb::MaterialType and the shaders' kMaterial<Name>.
#define RTB_MATERIAL_TYPES(X) X(Diffuse, 0u, "diffuse") X(Mirror, 1u, "mirror") X(Dielectric, 2u, "dielectric") \
  X(Conductor, 3u, "conductor")

// Material parameters beyond albedo and ior, X(type, name, default): members of rtb::Material
// and of the GPU's GpuMaterial, copied by the Vulkan engine and hashed by the scene checksum
// (at its default, a parameter adds nothing, so scenes without it keep their checksum).
#define RTB_MATERIAL_PARAMS(X) X(vec3, eta, 1.0f) X(vec3, k, 0.0f)  // conductor: n + i k per RGB channel

// 0u RTB_SCENE_FEATURES(RTB_FEATURE_PLUS_ONE) counts the features.
#define RTB_FEATURE_PLUS_ONE(name, id, test) +1u

#endif
