#pragma once
// The results page of an eval run (`tissueguard eval --report`): RESULTS.md, every number
// from the run's summary.json and table.md, read strictly (a key the writer always writes and
// the page needs is required: a missing or renamed one is a FormatError naming the file and
// the key, never a default); the figures and summary.json copied beside it into results/.
#include <string>

namespace tissueguard::run {

/// Writes DOCS/RESULTS.md from the run directory `run_dir` and copies its summary.json,
/// figures and each severity class's picture (its representative trial's final.png, as
/// severity_<class>.png) into DOCS/results/ (those generated files are replaced); `version`
/// is the program's, named in the page. Returns the page's path. Throws FormatError for a run
/// directory that is not one, io::OutputConflict when DOCS/results/ is the run itself.
/// `noise_dir` (may be empty): another run with noise draws whose detector noise floor the page
/// shows where `run_dir` has none; its summary is copied as results/noise_summary.json.
std::string write_report(const std::string& run_dir, const std::string& docs_dir,
                         const std::string& version, const std::string& noise_dir = "");

}  // namespace tissueguard::run
