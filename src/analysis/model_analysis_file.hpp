// /analysis/models: the chain models' numbers of `chainsim analyze` (analysis/model_analysis.hpp),
// one value per member, written beside the rest of /analysis (analysis_file.cpp).
#pragma once

#include <hdf5.h>

namespace chainsim {

struct Analysis;

// Creates ANALYSIS_GROUP/models; throws h5::Failure.
void write_model_analysis(hid_t analysis_group, const Analysis& an);

}  // namespace chainsim
