// `vcanoid plan "TEXT"`: interpret one utterance against the default robot
// and scene, print the plan and its validation as JSON. Exit 0 understood
// and safe (failed preconditions are in the JSON), 1 refused as unsafe or
// invalid, 2 not understood or needs clarification.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "host/language/interpreter.h"
#include "host/language/llm_interpreter.h"
#include "host/language/validator.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

int cmd_plan(int argc, char** argv) {
  CLI::App app{"vcanoid plan: interpret one utterance into a validated plan (JSON).\n"
               "Exit: 0 understood and safe, 1 refused as unsafe, 2 not understood or needs clarification."};
  std::string text, llm_url, llm_model = "default";
  bool holding = false, estopped = false;
  app.add_option("text", text, "what the operator says")->required();
  app.add_option("--llm", llm_url, "OpenAI-compatible server (http://host:port); default: deterministic");
  app.add_option("--llm-model", llm_model, "model name sent to the server")->capture_default_str();
  app.add_flag("--holding", holding, "the robot holds the red cup");
  app.add_flag("--estopped", estopped, "the e-stop is latched");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  language::WorldState world = language::default_world();
  if (holding) world.holding = "red_cup";
  world.estopped = estopped;
  language::Context ctx;
  language::DeterministicInterpreter det;
  language::Plan plan;
  std::string backend = det.name();
  if (!llm_url.empty()) {
    language::LlmInterpreter llm({llm_url, llm_model}, &det);
    plan = llm.interpret(text, world, ctx);
    backend = llm.name() + (llm.last_fallback().empty() ? "" : " (fell back: " + llm.last_fallback() + ")");
  } else {
    plan = det.interpret(text, world, ctx);
  }
  language::Validation v = language::validate(plan, text, world);
  nlohmann::json out = {{"input", text}, {"interpreter", backend}, {"plan", language::to_json(plan)},
                        {"validation", language::to_json(v)}};
  std::cout << out.dump(2) << "\n";
  return language::plan_exit_code(plan, v);
}

}  // namespace

VCANOID_COMMAND(plan, "interpret an utterance into a validated plan (JSON)", cmd_plan);

}  // namespace vcanoid::cli
