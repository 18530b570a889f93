# chainsim's own compile flags, set PRIVATE on each of its targets (chainsim_target_flags): a
# project linking the installed chainsim::core gets none of them, -march=native least of all.
# CHAINSIM_NATIVE_FLAGS is what the summary and the bench report.
# -fno-math-errno on every host build, not only the native one: with errno to set, sqrt is a
# library call and the force loops stay scalar (nothing in chainsim reads errno after a math
# function). Under nvcc the host compiler keeps its defaults.
set(CHAINSIM_NATIVE_FLAGS "")
if(NOT CHAINSIM_BACKEND STREQUAL "cuda")
  if(CHAINSIM_NATIVE)
    list(APPEND CHAINSIM_NATIVE_FLAGS -march=native)
  endif()
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    list(APPEND CHAINSIM_NATIVE_FLAGS -fno-math-errno)
  endif()
endif()

# Warnings as errors: CI keeps the tree warning-clean (.ci/run sets CHAINSIM_WERROR=ON in the
# environment, the default of a fresh build). Not under nvcc, whose -Werror means another thing.
set(_werror_default OFF)
if(DEFINED ENV{CHAINSIM_WERROR})
  set(_werror_default $ENV{CHAINSIM_WERROR})
endif()
option(CHAINSIM_WERROR "Warnings are errors (CI turns it on for its g++ builds)" ${_werror_default})
set(CHAINSIM_WERROR_FLAG "")
if(CHAINSIM_WERROR AND NOT CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper")
  set(CHAINSIM_WERROR_FLAG -Werror)
endif()

function(chainsim_target_flags target)
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra ${CHAINSIM_WERROR_FLAG}>
                                           ${CHAINSIM_NATIVE_FLAGS})
endfunction()

# The flags a C++ file of this build is compiled with, as one line (the bench prints it).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _type)
string(JOIN " " CHAINSIM_CXX_FLAGS_LINE ${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_type}} ${CHAINSIM_NATIVE_FLAGS})
string(STRIP "${CHAINSIM_CXX_FLAGS_LINE}" CHAINSIM_CXX_FLAGS_LINE)
