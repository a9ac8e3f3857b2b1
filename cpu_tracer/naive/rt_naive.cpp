// rt-naive: the Scratchapixel-style baseline renderer.
#include <CLI/CLI.hpp>

#include "naive/naive_engine.h"
#include "rtb/cli.h"

int main(int argc, char** argv) {
  rtb::CliSpec spec;
  spec.program = "rt-naive";
  spec.description = "rtbench naive CPU engine: one thread, every ray against every triangle";
  spec.factory = [](const rtb::EngineOptions& o) { return rtb::makeNaiveEngine(o); };
  spec.addOptions = [](CLI::App& app, rtb::EngineOptions& o) {
    CLI::App* cli = &app;
    static std::string real = "float";
    cli->add_option("--real", real, "Arithmetic precision: float or double")
        ->check(CLI::IsMember({"float", "double"}))
        ->each([&o](const std::string& v) { o.doublePrecision = v == "double"; });
    cli->add_flag("--watertight", o.watertight,
                  "Watertight triangle test (Woop, Benthin, Wald 2013) instead of Moeller-Trumbore");
    cli->add_flag("!--no-specialize", o.specialize,
                  "Run the integrator variant with every material and light branch instead of the scene's own");
  };
  spec.refusedFlags = {
      {"--threads",
       "rt-naive is single-threaded by design; use rt-embree --threads N for a multi-threaded CPU render"}};
  return rtb::runCli(argc, argv, spec);
}
