// hatch-eval --truth truth.json RESULTS.ndjson [--truth t2.json r2.ndjson ...] [--name NAME ...]
//            [--markdown FILE] [--json FILE]
// hatch-eval --suite MANIFEST.json [--title TITLE] [--markdown FILE] [--json FILE]
// The i-th --truth goes with the i-th results file; --suite reads a randomized suite's
// manifest instead (suite.hpp). The Markdown report is printed on stdout and, with
// --markdown, also written to FILE. Malformed input: message, exit 1.
#include <fstream>
#include <iostream>
#include <sstream>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "hatch/eval/eval.hpp"
#include "hatch/eval/suite.hpp"

namespace {

std::string ReadAll(const std::string& path) {
    std::ifstream in(path, std::ios::binary);
    if (!in) {
        throw hatch::eval::InputError(path + ": cannot open");
    }
    std::ostringstream s;
    s << in.rdbuf();
    return s.str();
}

void WriteAll(const std::string& path, const std::string& text) {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) {
        throw std::runtime_error(path + ": cannot write");
    }
}

std::string Stem(const std::string& path) {
    const std::size_t slash = path.find_last_of('/');
    std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
    const std::size_t dot = base.find('.');
    return dot == std::string::npos || dot == 0 ? base : base.substr(0, dot);
}

std::vector<hatch::eval::ResultCycle> ReadResults(const std::string& path) {
    std::ifstream in(path);
    if (!in) {
        throw hatch::eval::InputError(path + ": cannot open");
    }
    return hatch::eval::ParseResults(in, path);
}

// --reference: one JSON object, {"type": "corner_shifts", "reference": path, "files": [{"file",
// "cycles": [{"index", "found", "reference_found", "max_shift_m", "corners": {name: m}}]}]};
// null where a corner or a cycle has no counterpart.
int CompareWithReference(const std::string& reference_path,
                         const std::vector<std::string>& results,
                         const std::string& json_path) {
    const std::vector<hatch::eval::ResultCycle> reference = ReadResults(reference_path);
    nlohmann::json files = nlohmann::json::array();
    for (const std::string& path : results) {
        nlohmann::json cycles = nlohmann::json::array();
        for (const hatch::eval::CycleShift& s :
             hatch::eval::CornerShifts(ReadResults(path), reference)) {
            nlohmann::json corners = nlohmann::json::object();
            for (const auto& [key, shift] : s.corners) {
                corners[hatch::eval::CornerName(key)] =
                    shift ? nlohmann::json(*shift) : nlohmann::json(nullptr);
            }
            cycles.push_back({{"index", s.index},
                              {"found", s.found},
                              {"reference_found", s.reference_found},
                              {"max_shift_m", s.max_shift_m ? nlohmann::json(*s.max_shift_m)
                                                            : nlohmann::json(nullptr)},
                              {"corners", corners}});
        }
        files.push_back({{"file", path}, {"cycles", cycles}});
    }
    const nlohmann::json out = {
        {"type", "corner_shifts"}, {"reference", reference_path}, {"files", files}};
    std::cout << out.dump() << "\n";
    if (!json_path.empty()) {
        WriteAll(json_path, out.dump(2) + "\n");
    }
    return 0;
}

}  // namespace

int main(int argc, char** argv) {
    CLI::App app{"hatch-eval: hatchd results against hatch-sim truth (the paper's Table 1)"};
    std::vector<std::string> truths, results, names;
    std::string markdown_path, json_path;
    hatch::eval::EvalConfig cfg;
    std::string suite_path, title;
    app.add_option("--truth", truths, "truth.json from hatch-sim (one per results file)")
        ->allow_extra_args(false);
    app.add_option("results", results, "results.ndjson from hatchd replay");
    app.add_option("--suite", suite_path,
                   "a randomized suite's manifest (tools/random-suite.py) instead of --truth");
    app.add_option("--title", title, "--suite: the report's heading (default: the manifest's)");
    app.add_option("--name", names, "dataset names, in order (default: the results file's stem)")
        ->allow_extra_args(false);
    app.add_option("--markdown", markdown_path, "also write the Markdown report here");
    app.add_option("--json", json_path, "write the JSON report (with per-cycle details) here");
    std::string reference_path;
    app.add_option("--reference", reference_path,
                   "instead of truth: each results file's cycles against this run's, cycle by "
                   "cycle, corners by edge pair (JSON on stdout)");
    app.add_option("--stationary-tolerance-m", cfg.stationary_tolerance_m,
                   "a truth edge within this of its stretch's start has not moved (PSTD)")
        ->check(CLI::NonNegativeNumber);
    app.add_option("--stationary-tolerance-deg", cfg.stationary_tolerance_deg,
                   "the same for the edge angle")
        ->check(CLI::NonNegativeNumber);
    CLI11_PARSE(app, argc, argv);

    if (!suite_path.empty()) {
        if (!truths.empty() || !results.empty()) {
            std::cerr << "hatch-eval: --suite takes no --truth or results files\n";
            return 2;
        }
        try {
            const hatch::eval::SuiteInput in = hatch::eval::LoadSuite(suite_path, cfg);
            const std::string heading =
                !title.empty() ? title : (in.title.empty() ? "Randomized suite" : in.title);
            const auto report = hatch::eval::EvaluateSuite(in.scenes, in.methods);
            const std::string md = hatch::eval::SuiteMarkdown(report, heading);
            std::cout << md;
            if (!markdown_path.empty()) {
                WriteAll(markdown_path, md);
            }
            if (!json_path.empty()) {
                WriteAll(
                    json_path,
                    hatch::eval::SuiteJson(report, heading, in.info, in.scenes).dump(2) + "\n");
            }
        } catch (const std::exception& e) {
            std::cerr << "hatch-eval: " << e.what() << "\n";
            return 1;
        }
        return 0;
    }
    if (!reference_path.empty()) {
        if (!truths.empty() || results.empty()) {
            std::cerr << "hatch-eval: --reference takes results files and no --truth\n";
            return 2;
        }
        try {
            return CompareWithReference(reference_path, results, json_path);
        } catch (const std::exception& e) {
            std::cerr << "hatch-eval: " << e.what() << "\n";
            return 1;
        }
    }
    if (truths.empty() || results.empty()) {
        std::cerr << "hatch-eval: give --truth and results files, or --suite\n";
        return 2;
    }
    if (truths.size() != results.size()) {
        std::cerr << "hatch-eval: " << truths.size() << " --truth for " << results.size()
                  << " results files; give one --truth per results file\n";
        return 2;
    }
    if (!names.empty() && names.size() != results.size()) {
        std::cerr << "hatch-eval: " << names.size() << " --name for " << results.size()
                  << " results files\n";
        return 2;
    }
    try {
        std::vector<hatch::eval::DatasetEval> evals;
        for (std::size_t i = 0; i < results.size(); ++i) {
            const auto truth = hatch::eval::ParseTruth(ReadAll(truths[i]), truths[i]);
            std::ifstream in(results[i]);
            if (!in) {
                throw hatch::eval::InputError(results[i] + ": cannot open");
            }
            const auto res = hatch::eval::ParseResults(in, results[i]);
            evals.push_back(hatch::eval::Evaluate(truth, res, cfg,
                                                  names.empty() ? Stem(results[i]) : names[i]));
        }
        const std::string md = hatch::eval::MarkdownReport(evals);
        std::cout << md;
        if (!markdown_path.empty()) {
            WriteAll(markdown_path, md);
        }
        if (!json_path.empty()) {
            WriteAll(json_path, hatch::eval::JsonReport(evals).dump(2) + "\n");
        }
    } catch (const std::exception& e) {
        std::cerr << "hatch-eval: " << e.what() << "\n";
        return 1;
    }
    return 0;
}
