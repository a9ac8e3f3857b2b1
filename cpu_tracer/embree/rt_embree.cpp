// rt-embree: the shared Whitted integrator over Embree BVHs, image tiles on all cores.
#include <CLI/CLI.hpp>

#include "embree/embree_engine.h"
#include "rtb/cli.h"

int main(int argc, char** argv) {
  rtb::CliSpec spec;
  spec.program = "rt-embree";
  spec.description = "rtbench Embree CPU engine: Embree 3 BVH traversal, 16x16 tiles in parallel (TBB)";
  spec.factory = [](const rtb::EngineOptions& o) { return rtb::makeEmbreeEngine(o); };
  spec.addOptions = [](CLI::App& app, rtb::EngineOptions& o) {
    CLI::App* cli = &app;
    cli->add_option("--threads", o.threads, "Worker threads (0 = all cores)")->check(CLI::Range(0u, rtb::kMaxThreads));
    cli->add_option("--trace", o.trace,
                    "packet: primary and shadow rays in packets of the widest native width, the rest one at a time; "
                    "wavefront: secondary rays in packets too, depth by depth; single: every ray one at a time")
        ->check(CLI::IsMember({"packet", "wavefront", "single"}))
        ->capture_default_str();
    cli->add_flag("--robust-build", o.robustBuild,
                  "Build the BVH with RTC_SCENE_FLAG_ROBUST (no accuracy-reducing optimizations)");
    cli->add_flag("!--no-specialize", o.specialize,
                  "Run the integrator variant with every material and light branch instead of the scene's own");
  };
  return rtb::runCli(argc, argv, spec);
}
