// rt-vulkan: the Vulkan GPU engine (ray-query compute path or ray-tracing-pipeline path).
#include <CLI/CLI.hpp>

#include <iostream>
#include <string>
#include <vector>

#include "gpu_tracer/vulkan_engine.h"
#include "rtb/cli.h"

int main(int argc, char** argv) {
  static bool listDevices = false;
  rtb::CliSpec spec;
  spec.program = "rt-vulkan";
  spec.description = "rtbench Vulkan GPU engine: BLAS per mesh, TLAS, ray query or ray-tracing pipeline";
  spec.factory = [](const rtb::EngineOptions& o) { return rtb::makeVulkanEngine(o); };
  spec.addOptions = [](CLI::App& app, rtb::EngineOptions& o) {
    CLI::App* cli = &app;
    cli->add_option("--mode", o.mode, "auto (ray query where the device has it), query or pipeline")
        ->check(CLI::IsMember({"auto", "query", "pipeline"}));
    cli->add_option("--device", o.device, "Vulkan device index (see --list-devices); default: first with ray tracing");
    cli->add_flag("--list-devices", listDevices, "List Vulkan devices and their ray-tracing support, then exit");
    cli->add_flag("!--no-specialize", o.specialize,
                  "Compile every material and light branch instead of specializing on the scene's features");
    cli->add_flag("!--no-count-rays", o.countRays, "Do not count rays (timing runs: no counter atomics)");
  };
  spec.preRun = [] {
    if (!listDevices) return false;
    std::vector<std::string> skipped;
    const std::vector<std::string> lines = rtb::listVulkanDevices(&skipped);
    for (const std::string& s : skipped) std::cerr << "rt-vulkan: skipped Vulkan driver " << s << "\n";
    for (const std::string& line : lines) std::cout << line << "\n";
    return true;
  };
  return rtb::runCli(argc, argv, spec);
}
