#include "rtb/engine_registry.h"

#include <set>
#include <string>

#include <gtest/gtest.h>

namespace rtb {
namespace {

TEST(EngineRegistry, SpecsAreUniqueAndEachBinaryHasOneDefaultVariant) {
  std::set<std::string_view> specs;
  std::set<std::string_view> binariesInAll, binaries;
  for (const EngineVariant& v : kEngineVariants) {
    EXPECT_TRUE(specs.insert(v.spec).second) << v.spec << " listed twice";
    binaries.insert(v.binary);
    if (v.inAll) {
      EXPECT_TRUE(binariesInAll.insert(v.binary).second) << v.binary << " has two variants in all";
    }
    EXPECT_EQ(findEngineVariant(v.spec), &v);
  }
  EXPECT_EQ(binariesInAll, binaries);
  EXPECT_EQ(defaultEngineSet(), (std::vector<std::string>{"naive", "embree", "vulkan"}));
  EXPECT_EQ(findEngineVariant("embree:packet"), nullptr);
}

TEST(EngineRegistry, EachSpecSetsItsOptions) {
  EngineOptions o;
  findEngineVariant("naive-double")->setOptions(o);
  EXPECT_TRUE(o.doublePrecision);
  findEngineVariant("naive")->setOptions(o);
  EXPECT_FALSE(o.doublePrecision);
  findEngineVariant("embree:wavefront")->setOptions(o);
  EXPECT_EQ(o.trace, "wavefront");
  findEngineVariant("vulkan:pipeline")->setOptions(o);
  EXPECT_EQ(o.mode, "pipeline");
}

TEST(EngineRegistry, CommandNamesTheBinaryAndTheFlagsOfTheVariant) {
  EXPECT_EQ(engineCommand("naive"), "rt-naive");
  EXPECT_EQ(engineCommand("naive-double-watertight"), "rt-naive --real double --watertight");
  EXPECT_EQ(engineCommand("naive-watertight"), "rt-naive --watertight");
  EXPECT_EQ(engineCommand("embree:single"), "rt-embree --trace single");
  EXPECT_EQ(engineCommand("vulkan:query"), "rt-vulkan --mode query");
  EXPECT_EQ(engineCommand("vulkan"), "rt-vulkan");
  EXPECT_EQ(engineCommand("other"), "rt-other");
  EXPECT_TRUE(engineBinaryIsGpu("rt-vulkan"));
  EXPECT_FALSE(engineBinaryIsGpu("rt-embree"));
  EXPECT_FALSE(engineBinaryIsGpu("rt-other"));
}

}  // namespace
}  // namespace rtb
