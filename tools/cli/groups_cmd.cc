// `vcanoid bench NAME` and `vcanoid eval NAME`: benchmarks and evaluations
// that print figures (ratios against a baseline measured in the same run).
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

int cmd_bench(int argc, char** argv) { return dispatch_group(Group::kBench, "bench", argc, argv); }
int cmd_eval(int argc, char** argv) { return dispatch_group(Group::kEval, "eval", argc, argv); }

}  // namespace

VCANOID_COMMAND(bench, "benchmarks that print figures (vcanoid bench --help lists them)", cmd_bench);
VCANOID_COMMAND(eval, "evaluations that print figures (vcanoid eval --help lists them)", cmd_eval);

}  // namespace vcanoid::cli
