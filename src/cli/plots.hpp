// The plot scripts (share/chainsim/plot_*.py, src/common/share_files.hpp), run by the Python that
// has h5py and matplotlib (CHAINSIM_PYTHON, found at configure time).
#pragma once

#include <string>
#include <vector>

namespace chainsim {

// Runs `python share/chainsim/SCRIPT ARGS...`; throws std::runtime_error when it fails.
void run_plot_script(const std::string& script, const std::vector<std::string>& args);

// The paper's figures of a run file into DIR (plot_paper.py, which reads /analysis).
void plot_run(const std::string& h5, const std::string& dir);

// `chainsim run --plot DIR`: the analysis of the file written to /analysis, then plot_run.
void analyze_and_plot(const std::string& h5, const std::string& dir);

}  // namespace chainsim
