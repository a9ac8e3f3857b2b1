// The GLSL versions of the shared contract math (common/shading/), evaluated on the Vulkan device by
// a compute shader (shaders/shading_probe.comp), held to the tables the C++ versions are held to in
// common/src/shading_stability_test.cpp: Fresnel and refraction at the edges (cos 1, exact grazing,
// within 1e-7 of the critical angle from both sides, ior 1, 1.0001, 1.33, 1.5, 2.42, 4, 0.75), the
// identities everywhere, and float-vs-double error bounds over dense angle sweeps (printed as a
// table). The integer sampling hash and the robust offset are compared with the C++ versions bit
// for bit. Runs with VK_LAYER_KHRONOS_validation and fails on any message; skips, with the reason,
// where no Vulkan device can be created.
#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <vector>

#include "gpu_tracer/vk_context.h"
#include "rtb/error.h"
#include "rtb/shading.h"
#include "spirv/shading_probe_comp.h"

namespace rtb {
namespace {

using namespace rtb::vk;

const bool kValidationOn = [] { return setenv("RTB_VALIDATION", "1", 0) == 0; }();

// std430 layouts of shading_probe.comp.
struct ProbeIn {
  glm::vec4 dIor, nEta, pCos;
  glm::uvec4 hash;
};
struct ProbeOut {
  glm::vec4 kr, refracted, reflected, robust;
  glm::uvec4 hash;
};
static_assert(sizeof(ProbeIn) == 64 && sizeof(ProbeOut) == 80);

const double kIors[] = {1.0, 1.0001, 1.33, 1.5, 2.42, 4.0, 0.75};
constexpr double kHalfPi = 1.5707963267948966;

// Runs the probe over `in` on the first usable device; nullopt (and `why`) when there is none.
std::optional<std::vector<ProbeOut>> runProbe(const std::vector<ProbeIn>& in, std::string& why) {
  std::optional<Context> ctx;
  try {
    ctx.emplace(-1);
  } catch (const Error& e) {
    why = e.what();
    return std::nullopt;
  }
  const VkDevice dev = ctx->device;
  const VkDeviceSize inBytes = in.size() * sizeof(ProbeIn), outBytes = in.size() * sizeof(ProbeOut);
  Buffer inputs =
      ctx->createBuffer(inBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryKind::HostVisible, "probe inputs");
  Buffer outputs =
      ctx->createBuffer(outBytes, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT, MemoryKind::HostVisible, "probe outputs");
  std::memcpy(inputs.mapped, in.data(), inBytes);

  VkDescriptorSetLayoutBinding bindings[2] = {};
  for (std::uint32_t b = 0; b < 2; ++b)
    bindings[b] = {b, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr};
  VkDescriptorSetLayoutCreateInfo lci{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO};
  lci.bindingCount = 2;
  lci.pBindings = bindings;
  VkDescriptorSetLayout rawSetLayout;
  RTB_VK(vkCreateDescriptorSetLayout(dev, &lci, nullptr, &rawSetLayout));
  DescriptorSetLayout setLayout(dev, rawSetLayout);

  const PipelineLayout layout =
      pipelineLayout(dev, rawSetLayout, VkPushConstantRange{VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(std::uint32_t)});
  const ShaderModule module = shaderModule(dev, shading_probe_comp);
  VkComputePipelineCreateInfo cci{VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO};
  cci.stage = {VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO};
  cci.stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
  cci.stage.module = module;
  cci.stage.pName = "main";
  cci.layout = layout;
  VkPipeline rawPipeline;
  RTB_VK(vkCreateComputePipelines(dev, VK_NULL_HANDLE, 1, &cci, nullptr, &rawPipeline));
  Pipeline pipeline(dev, rawPipeline);

  VkDescriptorPoolSize ps{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 2};
  VkDescriptorPoolCreateInfo pci{VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO};
  pci.maxSets = 1;
  pci.poolSizeCount = 1;
  pci.pPoolSizes = &ps;
  VkDescriptorPool rawPool;
  RTB_VK(vkCreateDescriptorPool(dev, &pci, nullptr, &rawPool));
  DescriptorPool pool(dev, rawPool);
  VkDescriptorSetAllocateInfo ai{VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO};
  ai.descriptorPool = pool;
  ai.descriptorSetCount = 1;
  ai.pSetLayouts = &rawSetLayout;
  VkDescriptorSet set;
  RTB_VK(vkAllocateDescriptorSets(dev, &ai, &set));
  VkDescriptorBufferInfo infos[2] = {{inputs.handle, 0, VK_WHOLE_SIZE}, {outputs.handle, 0, VK_WHOLE_SIZE}};
  VkWriteDescriptorSet writes[2] = {};
  for (std::uint32_t b = 0; b < 2; ++b) {
    writes[b] = {VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET};
    writes[b].dstSet = set;
    writes[b].dstBinding = b;
    writes[b].descriptorCount = 1;
    writes[b].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[b].pBufferInfo = &infos[b];
  }
  vkUpdateDescriptorSets(dev, 2, writes, 0, nullptr);

  const std::uint32_t count = std::uint32_t(in.size());
  ctx->submitAndWait([&](VkCommandBuffer cmd) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, pipeline);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, layout, 0, 1, &set, 0, nullptr);
    vkCmdPushConstants(cmd, layout, VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof count, &count);
    vkCmdDispatch(cmd, (count + 63) / 64, 1, 1);
  });
  // submitAndWait's fence wait makes device writes visible to the host for this host-coherent memory.
  std::vector<ProbeOut> out(in.size());
  std::memcpy(out.data(), outputs.mapped, outBytes);
  return out;
}

// Direction at angle `a` from the normal (0,1,0), entering (from above) or leaving (from below).
glm::dvec3 dirAt(double a, bool entering) { return {std::sin(a), entering ? -std::cos(a) : std::cos(a), 0.0}; }

struct Case {
  double angle, ior;
  bool entering;
};

// The edge cases (as in the C++ table) followed by the dense sweep of each ior and side.
std::vector<Case> cases(int sweepSteps) {
  std::vector<Case> c;
  for (double ior : kIors) {
    for (bool entering : {true, false}) {
      const double ratio = entering ? ior : 1.0 / ior;
      std::vector<double> angles = {0.0, kHalfPi, 1e-7, kHalfPi - 1e-7};
      if (ratio < 1) {
        const double crit = std::asin(ratio);
        for (double e : {1e-7, 1e-6, 1e-4}) angles.insert(angles.end(), {crit - e, crit, crit + e});
      }
      for (double a : angles) c.push_back({a, ior, entering});
    }
  }
  for (double ior : kIors)
    for (bool entering : {true, false})
      for (int k = 0; k <= sweepSteps; ++k) c.push_back({kHalfPi * k / sweepSteps, ior, entering});
  return c;
}

std::vector<ProbeIn> inputsFor(const std::vector<Case>& cs) {
  std::vector<ProbeIn> in;
  in.reserve(cs.size());
  for (std::size_t i = 0; i < cs.size(); ++i) {
    const Case& c = cs[i];
    const glm::vec3 d(dirAt(c.angle, c.entering));
    ProbeIn r;
    r.dIor = glm::vec4(d, float(c.ior));
    r.nEta = glm::vec4(0, 1, 0, float(c.entering ? 1.0 / c.ior : c.ior));
    // Points for the robust offset on both sides of the 1/32 switch, across magnitudes.
    const float mag = std::ldexp(1.0f, int(i % 40) - 20);
    r.pCos = glm::vec4(mag * (i % 2 ? -1.0f : 1.0f), -mag * 0.37f, mag * 3.1f, float(std::cos(c.angle)));
    r.hash =
        glm::uvec4(std::uint32_t(i * 2654435761u), std::uint32_t(i % 4096), std::uint32_t(i / 7), (i % 3) ? 4u : 1u);
    in.push_back(r);
  }
  return in;
}

std::int64_t ulpDistance(float a, float b) {
  std::int32_t ia, ib;
  std::memcpy(&ia, &a, 4);
  std::memcpy(&ib, &b, 4);
  if (ia < 0) ia = std::int32_t(0x80000000u) - ia;
  if (ib < 0) ib = std::int32_t(0x80000000u) - ib;
  return std::abs(std::int64_t(ia) - std::int64_t(ib));
}

TEST(GlslShading, IdentitiesHoldAtTheEdgesAndErrorsStayWithinTheCppBounds) {
  const std::vector<Case> cs = cases(20000);
  const std::vector<ProbeIn> in = inputsFor(cs);
  std::string why;
  const auto out = runProbe(in, why);
  if (!out) GTEST_SKIP() << why;
  EXPECT_EQ(validationMessageCount(), 0u);

  struct Stats {
    double krVsDouble = 0, krVsDoubleCrit = 0, dirVsDouble = 0, dirVsDoubleCrit = 0, krVsCpu = 0, dirVsCpu = 0;
  };
  std::vector<Stats> stats(std::size(kIors) * 2);
  std::int64_t robustUlpFar = 0, robustUlpNear = 0;
  double cos2Err = 0;
  for (std::size_t i = 0; i < cs.size(); ++i) {
    const Case& c = cs[i];
    const ProbeOut& g = (*out)[i];
    const ProbeIn& r = in[i];
    SCOPED_TRACE("angle " + std::to_string(c.angle) + " ior " + std::to_string(c.ior) +
                 (c.entering ? " entering" : " leaving"));
    // The identities, on the GPU's own numbers.
    const float kr = g.kr.x;
    ASSERT_TRUE(kr >= 0 && kr <= 1) << kr;
    ASSERT_TRUE(g.kr.y >= 0 && g.kr.y <= 1) << g.kr.y;
    ASSERT_EQ(kr + (1.0f - kr), 1.0f);
    ASSERT_TRUE(std::isfinite(g.refracted.x) && std::isfinite(g.refracted.y) && std::isfinite(g.refracted.z));
    if (kr < 1) {
      ASSERT_NEAR(glm::length(glm::vec3(g.refracted)), 1.0f, 1e-6f);
      ASSERT_LE(g.refracted.y * (c.entering ? 1 : -1), 0.0f);  // continues to the far side
    } else {
      ASSERT_EQ(glm::vec3(g.refracted), glm::vec3(0));
    }
    if (c.ior == 1.0) {
      ASSERT_EQ(kr, 0.0f);  // no interface
    }
    ASSERT_NEAR(glm::length(glm::vec3(g.reflected)), 1.0f, 1e-6f);

    // Against the C++ float and double versions of the same functions.
    const glm::vec3 d(r.dIor), n(r.nEta);
    const auto cpu = Shading<float>::dielectricInterface(d, n, r.dIor.w);
    const auto dbl = Shading<double>::dielectricInterface(glm::dvec3(d), glm::dvec3(n), double(r.dIor.w));
    const double crit = (c.entering ? c.ior : 1.0 / c.ior) < 1 ? std::asin(c.entering ? c.ior : 1.0 / c.ior) : -1;
    const std::size_t slot = std::size_t(std::find(std::begin(kIors), std::end(kIors), c.ior) - std::begin(kIors)) * 2 +
                             (c.entering ? 0 : 1);
    Stats& st = stats[slot];
    const double dk = std::abs(double(kr) - dbl.kr);
    const bool nearCritical = crit > 0 && std::abs(c.angle - crit) < 1e-3;
    double& krSlot = nearCritical ? st.krVsDoubleCrit : st.krVsDouble;
    krSlot = std::max(krSlot, dk);
    double& dirSlot = nearCritical ? st.dirVsDoubleCrit : st.dirVsDouble;
    st.krVsCpu = std::max(st.krVsCpu, std::abs(double(kr) - double(cpu.kr)));
    if (kr < 1 && dbl.kr < 1)
      dirSlot = std::max(dirSlot, glm::length(glm::dvec3(glm::vec3(g.refracted)) - dbl.refracted));
    if (kr < 1 && cpu.kr < 1)
      st.dirVsCpu = std::max(st.dirVsCpu, double(glm::length(glm::vec3(g.refracted) - cpu.refracted)));
    // Absolute, in units of the float epsilon of its largest term (it cancels to 0 at the critical angle).
    const float eta = r.nEta.w, cosi = r.pCos.w;
    const double scale = std::max(1.0, double(eta) * eta) * 1.1920929e-7;
    cos2Err = std::max(cos2Err, std::abs(double(g.kr.z) - f32::transmittedCos2(eta, cosi)) / scale);

    // Bit for bit: the integer hash and the sample offsets it makes; the robust offset's ULP path.
    ASSERT_EQ(g.hash.x, pcgHash(r.hash.x));
    ASSERT_EQ(g.hash.y, sampleHash(r.hash.x, r.hash.y, r.hash.z));
    const glm::vec2 so = sampleOffset(r.hash.x, r.hash.y, r.hash.z, r.hash.w);
    ASSERT_EQ(g.hash.z, std::bit_cast<std::uint32_t>(so.x));
    ASSERT_EQ(g.hash.w, std::bit_cast<std::uint32_t>(so.y));
    const glm::vec3 robust = Shading<float>::offsetRobust(glm::vec3(r.pCos), n);
    for (int k = 0; k < 3; ++k) {
      const std::int64_t u = ulpDistance(g.robust[k], robust[k]);
      std::int64_t& worst = std::abs(r.pCos[k]) < 1.0f / 32.0f ? robustUlpNear : robustUlpFar;
      worst = std::max(worst, u);
    }
  }

  std::printf(
      "GLSL vs C++ double and float (near crit: within 1e-3 rad of the critical angle)\n"
      "%-8s %-9s %12s %12s %12s %12s %12s %12s\n",
      "ior", "side", "|dkr| dbl", "near crit", "|ddir| dbl", "near crit", "|dkr| C++", "|ddir| C++");
  for (std::size_t k = 0; k < std::size(kIors); ++k) {
    for (int side = 0; side < 2; ++side) {
      const double ior = kIors[k];
      const Stats& st = stats[k * 2 + side];
      std::printf("%-8g %-9s %12.3g %12.3g %12.3g %12.3g %12.3g %12.3g\n", ior, side ? "leaving" : "entering",
                  st.krVsDouble, st.krVsDoubleCrit, st.dirVsDouble, st.dirVsDoubleCrit, st.krVsCpu, st.dirVsCpu);
      // The bounds the C++ float versions meet (shading_stability_test.cpp): GLSL's looser
      // division and sqrt (Vulkan allows 2.5 and 3 ULP) must still fit them.
      const std::string what = std::to_string(ior) + (side ? " leaving" : " entering");
      const bool hasCritical = (side == 0 ? ior : 1.0 / ior) < 1;
      if (!hasCritical && std::abs(ior - 1) > 0.01) {
        EXPECT_LT(st.krVsDouble, 1e-6) << what;
        EXPECT_LT(st.dirVsDouble, 5e-7) << what;
      } else if (!hasCritical) {
        EXPECT_LT(st.krVsDouble, 1e-4) << what;
        EXPECT_LT(st.dirVsDouble, 5e-6) << what;
      } else {
        EXPECT_LT(st.krVsDouble, 2e-4) << what;
        EXPECT_LT(st.dirVsDouble, 1e-4) << what;
        EXPECT_LT(st.krVsDoubleCrit, ior < 1.01 ? 2e-2 : 1e-3) << what;
        // The refracted direction is ill-conditioned there too (grazing exit, d(dir)/da ~
        // 1/sqrt(a_c - a)): about sqrt(float epsilon) = 3.5e-4 within 1e-7 rad of it.
        EXPECT_LT(st.dirVsDoubleCrit, 2e-3) << what;
      }
    }
  }
  std::printf(
      "transmittedCos2: max %.3g eps from C++; robust offset: %lld ULP (|p| >= 1/32), %lld ULP (near the origin)\n",
      cos2Err, (long long)robustUlpFar, (long long)robustUlpNear);
  // The ULP path is integer arithmetic on the bits: exact. Near the origin p + n/65536 is one
  // rounding (or a fused multiply-add): at most 1 ULP apart.
  EXPECT_EQ(robustUlpFar, 0);
  EXPECT_LE(robustUlpNear, 1);
  // (1 - eta^2) + eta^2 cos^2: a handful of roundings, each possibly fused on the GPU.
  EXPECT_LE(cos2Err, 4.0);
}

}  // namespace
}  // namespace rtb
