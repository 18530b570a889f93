# chainsim's own compile flags, set PRIVATE on each of its targets (chainsim_target_flags): a
# project linking the installed chainsim::core gets none of them, -march=native least of all.
# CHAINSIM_NATIVE_FLAGS is what the summary and the bench report.
set(CHAINSIM_NATIVE_FLAGS "")
if(CHAINSIM_NATIVE AND NOT CHAINSIM_BACKEND STREQUAL "cuda")
  set(CHAINSIM_NATIVE_FLAGS -march=native -fno-math-errno)
endif()

function(chainsim_target_flags target)
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra> ${CHAINSIM_NATIVE_FLAGS})
endfunction()

# The flags a C++ file of this build is compiled with, as one line (the bench prints it).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _type)
string(JOIN " " CHAINSIM_CXX_FLAGS_LINE ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_type}} ${CHAINSIM_NATIVE_FLAGS})
string(STRIP "${CHAINSIM_CXX_FLAGS_LINE}" CHAINSIM_CXX_FLAGS_LINE)
