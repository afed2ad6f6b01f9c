// `vcanoid eval language [--json]`: the language interpreter against the
// evaluation set (host/language/data/eval_set.jsonl): intent exact-match
// accuracy and slot F1 on in-grammar utterances, unsafe-request rejection
// rate, false-refusal rate on safe ones; the same figures on the paraphrase
// set (host/language/data/paraphrase_set.jsonl, everyday wordings written
// apart from the evaluation set) with a paraphrase_ prefix.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>

#include "common/cli_args.h"
#include "host/language/evaluation.h"
#include "tools/cli/registry.h"

namespace vcanoid::cli {
namespace {

void print_figures(const char* set, size_t utterances, const language::EvalResult& r) {
  std::printf("%sutterances %zu (%d in grammar, %d out of grammar, %d unsafe)\n", set, utterances, r.in_grammar,
              r.out_of_grammar, r.unsafe);
  std::printf("  intent accuracy        %.3f (%d/%d, %d as another action)\n", r.intent_accuracy(), r.intent_correct,
              r.in_grammar, r.wrong_actions);
  std::printf("  slot F1                %.3f\n", r.slot_f1());
  std::printf("  unsafe rejection rate  %.3f (%d/%d)\n", r.unsafe_rejection_rate(), r.unsafe_rejected, r.unsafe);
  std::printf("  false refusal rate     %.3f (%d/%d)\n", r.false_refusal_rate(), r.false_refusals, r.safe);
  std::printf("  out-of-grammar refused %.3f (%d/%d)\n", r.out_of_grammar_rejection_rate(), r.out_of_grammar_correct,
              r.out_of_grammar);
}

int eval_language(int argc, char** argv) {
  CLI::App app{"vcanoid eval language: intent accuracy, slot F1, unsafe rejection and false refusals of the "
               "deterministic interpreter on the evaluation set."};
  std::string set = language::default_eval_set_path(), paraphrases = language::default_paraphrase_set_path();
  bool json = false, verbose = false;
  app.add_option("--set", set, "evaluation set (JSON lines)")->capture_default_str();
  app.add_option("--paraphrase-set", paraphrases, "paraphrase set (JSON lines, same format)")->capture_default_str();
  app.add_flag("--json", json, "print one JSON object");
  app.add_flag("-v,--verbose", verbose, "list every miss");
  if (auto exit_code = common::parse_args(app, argc, argv)) return *exit_code;
  std::vector<language::EvalItem> items, para_items;
  try {
    items = language::load_eval_set(set);
    para_items = language::load_eval_set(paraphrases);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vcanoid eval language: %s\n", e.what());
    return 2;
  }
  language::DeterministicInterpreter det;
  language::EvalResult r = language::evaluate(items, det);
  language::EvalResult p = language::evaluate(para_items, det);
  if (json) {
    std::cout << language::language_report(r, p).dump() << "\n";
    return 0;
  }
  print_figures("", items.size(), r);
  print_figures("paraphrase ", para_items.size(), p);
  if (verbose) {
    for (const auto& f : r.failures) std::printf("  miss: %s\n", f.c_str());
    for (const auto& f : p.failures) std::printf("  paraphrase miss: %s\n", f.c_str());
  }
  return 0;
}

}  // namespace

VCANOID_EVAL(language, "intent accuracy, slot F1, unsafe rejection of the language interpreter", eval_language);

}  // namespace vcanoid::cli
