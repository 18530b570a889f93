// The double-precision batches: every method's kernels for every execution space of this build
// (declared extern in batch.hpp; batches_float.cpp holds the other precision).
#include "ensemble/batch.hpp"

namespace chainsim {

#ifdef CHAINSIM_DEVICE_KERNELS_ONLY  // the CUDA compile check (CMakeLists.txt)
CHAINSIM_ON_CUDA(CHAINSIM_MAKE_BATCH, double)
#else
CHAINSIM_ON_EACH_SPACE(CHAINSIM_MAKE_BATCH, double)
#endif

}  // namespace chainsim
