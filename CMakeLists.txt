cmake_minimum_required(VERSION 3.21)
project(chainsim VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
include(GNUInstallDirs)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CHAINSIM_BACKEND "openmp" CACHE STRING "Kokkos execution space chainsim runs on: openmp, serial, threads, cuda")
set_property(CACHE CHAINSIM_BACKEND PROPERTY STRINGS openmp serial threads cuda)
# Off by default so that an installed chainsim runs on any CPU of its kind; the presets turn it on.
option(CHAINSIM_NATIVE "Tune for this CPU (-march=native; -fno-math-errno is on in every host build)" OFF)
option(CHAINSIM_BUILD_TESTS "Build the Catch2 test suite" ON)
option(CHAINSIM_ENABLE_MPI "MPI ranks share an ensemble (Open MPI + Debian's parallel HDF5; cmake/setup-deps.sh openmp mpi)" OFF)

# Kokkos: found (a given one, or cmake/setup-deps.sh's newest), or configured from a source tree
# (CHAINSIM_KOKKOS_SOURCE, the compile-only CUDA check); version and backend checked.
include(cmake/kokkos.cmake)
if(CHAINSIM_ENABLE_MPI)
  find_package(MPI REQUIRED COMPONENTS CXX)
  # Debian's libhdf5-openmpi-dev: FindHDF5 takes h5pcc (the parallel wrapper) over h5cc.
  set(HDF5_PREFER_PARALLEL TRUE)
endif()
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(ZLIB REQUIRED)  # crc32 of the checkpoint checksums (HDF5's deflate needs it anyway)
if(CHAINSIM_ENABLE_MPI AND NOT HDF5_IS_PARALLEL)
  message(FATAL_ERROR "CHAINSIM_ENABLE_MPI=ON needs the parallel HDF5 (found a serial one). "
                      "Install it with: cmake/setup-deps.sh --install openmp mpi")
endif()
find_package(fmt REQUIRED)
# toml++ (Debian libtomlplusplus-dev), used header-only by the scene parser (src/model/scene_toml.hpp):
# only its headers are needed.
find_path(TOMLPLUSPLUS_INCLUDE_DIR toml++/toml.h REQUIRED)
find_package(CLI11 REQUIRED)

# The git revision goes into one generated file, remade before every build (cmake/revision.cmake).
find_package(Git QUIET)
set(CHAINSIM_REVISION_CPP ${PROJECT_BINARY_DIR}/generated/revision.cpp)
set(REVISION_SOURCE_DIR ${PROJECT_SOURCE_DIR})
set(REVISION_OUT ${CHAINSIM_REVISION_CPP})
include(cmake/revision.cmake)
add_custom_target(chainsim_revision
  COMMAND ${CMAKE_COMMAND} -DGIT_EXECUTABLE=${GIT_EXECUTABLE} -DREVISION_SOURCE_DIR=${PROJECT_SOURCE_DIR}
          -DREVISION_OUT=${CHAINSIM_REVISION_CPP} -P ${PROJECT_SOURCE_DIR}/cmake/revision.cmake
  BYPRODUCTS ${CHAINSIM_REVISION_CPP} VERBATIM)

# Plots need h5py and matplotlib; Debian installs them for /usr/bin/python3, which may not be
# the python3 on PATH. Take the first interpreter that has both.
set(CHAINSIM_PYTHON "" CACHE FILEPATH "Python interpreter with h5py and matplotlib (found if empty)")
if(NOT CHAINSIM_PYTHON)
  find_program(_py_path python3)
  foreach(_py /usr/bin/python3 ${_py_path})
    if(EXISTS "${_py}")
      execute_process(COMMAND ${_py} -c "import h5py, matplotlib" RESULT_VARIABLE _py_rc OUTPUT_QUIET ERROR_QUIET)
      if(_py_rc EQUAL 0)
        set(CHAINSIM_PYTHON "${_py}" CACHE FILEPATH "" FORCE)
        break()
      endif()
    endif()
  endforeach()
endif()

# The CUDA compile check (cmake/cuda-compile-check.sh) compiles the device space's units only:
# the host spaces' kernels are the host builds' code, compiled and tested there; nothing links.
option(CHAINSIM_DEVICE_KERNELS_ONLY "the device space's kernel units only (compile checks; does not link)" OFF)
# The kernels of this Kokkos' other host spaces (Serial beside OpenMP), which the kernel tests
# compare every backend with and the bench measures. OFF: the build's own space only (CI's
# Kokkos 3.4 stage, where they were a third of the compile time); the tests then compare with
# the build's space, and there is no bench.
option(CHAINSIM_HOST_SPACE_KERNELS "compile the kernels of the other host spaces (Serial) for the tests and the bench" ON)
# Which host spaces have kernels in this build (CHAINSIM_KERNELS_ON_SERIAL, ..., for the tests).
foreach(_backend serial openmp threads)
  string(TOUPPER ${_backend} _upper)
  set(_enable ${_upper})
  if(_backend STREQUAL "threads" AND Kokkos_VERSION VERSION_LESS 4)
    set(_enable PTHREAD)
  endif()
  if(CHAINSIM_BACKEND STREQUAL _backend OR
     (Kokkos_ENABLE_${_enable} AND CHAINSIM_HOST_SPACE_KERNELS AND NOT CHAINSIM_DEVICE_KERNELS_ONLY))
    set(CHAINSIM_KERNELS_ON_${_upper} 1)
  else()
    set(CHAINSIM_KERNELS_ON_${_upper} 0)
  endif()
endforeach()
configure_file(cmake/chainsim_config.hpp.in ${PROJECT_BINARY_DIR}/generated/chainsim_config.hpp @ONLY)

# Project code is warning-clean; the flags go on each of chainsim's own targets, PRIVATE, so that
# nothing reaches a project that links chainsim::core (cmake/flags.cmake).
include(cmake/flags.cmake)

# The kernels: one unit per kernel family and precision, generated from the table in
# kernels/families.hpp (one entry a line, the name first), so that the build spreads over the
# cores and an edit to one family's law recompiles that family's units. CHAINSIM_FAMILIES picks
# which families this build compiles (all, or a list: -DCHAINSIM_FAMILIES=paper for a fast loop);
# a scene that needs one left out is refused before any work, naming it and this option.
file(STRINGS kernels/families.hpp _family_lines REGEX "^ *\\{\"[a-z0-9_]+\",")
set(CHAINSIM_ALL_FAMILIES)
foreach(_line IN LISTS _family_lines)
  string(REGEX REPLACE "^ *\\{\"([a-z0-9_]+)\",.*" "\\1" _name "${_line}")
  list(APPEND CHAINSIM_ALL_FAMILIES ${_name})
  # The headers its unit includes: its law (kernels/laws/), and its bond's (kernels/bonds/) with
  # the general law (a bond's striker contact).
  string(REGEX REPLACE "^[^,]*, *ForceLaw::([A-Za-z]+), *BondKind::([A-Za-z]+),.*" "\\1;\\2" _tags "${_line}")
  list(GET _tags 0 _law)
  list(GET _tags 1 _bond)
  set(_headers)
  foreach(_tag ${_law} ${_bond})
    string(REGEX REPLACE "([a-z])([A-Z])" "\\1_\\2" _tag "${_tag}")
    string(TOLOWER "${_tag}" _tag)
    list(APPEND _headers ${_tag})
  endforeach()
  if(_bond STREQUAL "None")
    list(GET _headers 0 _law)
    set(CHAINSIM_FAMILY_INCLUDES_${_name} "#include \"kernels/laws/${_law}.hpp\"\n")
  else()
    list(GET _headers 1 _bond)
    set(CHAINSIM_FAMILY_INCLUDES_${_name} "#include \"kernels/bonds/${_bond}.hpp\"\n#include \"kernels/laws/general.hpp\"\n")
  endif()
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/kernels/families.hpp)
# cover: the families that compile each law, bond and variant once (kCoverFamilies).
file(READ kernels/families.hpp _families_text)
string(REGEX MATCH "kCoverFamilies\\[\\] = {([^}]*)}" _cover "${_families_text}")
string(REGEX REPLACE "[\" \n]" "" _cover "${CMAKE_MATCH_1}")
string(REPLACE "," ";" CHAINSIM_COVER_FAMILIES "${_cover}")
set(CHAINSIM_FAMILIES "all" CACHE STRING
    "the kernel families to build: all, cover (each law, bond and variant once), or a list of kernels/families.hpp's names (cover may be one of them)")
# The other host spaces' kernels (Serial: the kernel tests' reference, the bench's one thread)
# need only reach every code path once: a difference from Serial in any family's code shows in
# the cover's. With the paper's chain laid flat (hertz_free: the tests' solitary waves). Of the
# families CHAINSIM_FAMILIES builds; all for a Serial reference of each.
set(CHAINSIM_HOST_SPACE_FAMILIES "cover,hertz_free" CACHE STRING
    "the kernel families of the other host spaces (Serial), of those CHAINSIM_FAMILIES builds: cover, all or a list")

# The precisions of the kernels (a member's integrator.precision): both by default. double alone
# halves the kernel units, for a fast loop and for CI's extra builds (every reference scene is
# double); a scene with a member in a precision left out is refused before any work.
set(CHAINSIM_PRECISIONS "double,float" CACHE STRING "the precisions of the kernels to build: double,float, double or float")

# CHAINSIM_KERNEL_OBJECTS names a build directory of the same sources, compiler and Kokkos whose
# family objects this build links instead of compiling them: the sanitizer check (preset
# asan-host: its host code instrumented, the kernels as the tested build's) and the MPI check
# take build/openmp's. The family units include no configured header, HDF5 or MPI (only kernels/):
# the same objects serve any of these builds, and their families are that build's.
set(CHAINSIM_KERNEL_OBJECTS "" CACHE PATH "a build directory whose kernel objects to link instead of compiling them")
if(CHAINSIM_KERNEL_OBJECTS)  # the objects must come from this compiler and this Kokkos
  load_cache(${CHAINSIM_KERNEL_OBJECTS} READ_WITH_PREFIX _kernels_ CMAKE_CXX_COMPILER Kokkos_DIR CHAINSIM_FAMILIES
             CHAINSIM_HOST_SPACE_FAMILIES CHAINSIM_PRECISIONS)
  if(NOT _kernels_CMAKE_CXX_COMPILER STREQUAL CMAKE_CXX_COMPILER OR NOT _kernels_Kokkos_DIR STREQUAL Kokkos_DIR)
    message(FATAL_ERROR "CHAINSIM_KERNEL_OBJECTS: ${CHAINSIM_KERNEL_OBJECTS} was built by "
                        "${_kernels_CMAKE_CXX_COMPILER} with the Kokkos of ${_kernels_Kokkos_DIR}, this build uses "
                        "${CMAKE_CXX_COMPILER} and ${Kokkos_DIR}")
  endif()
  foreach(_option CHAINSIM_FAMILIES CHAINSIM_HOST_SPACE_FAMILIES CHAINSIM_PRECISIONS)
    if(_kernels_${_option})
      set(${_option} "${_kernels_${_option}}" CACHE STRING "" FORCE)
    endif()
  endforeach()
endif()

# The families a CHAINSIM_FAMILIES-style value names (all, cover, or a list of names and cover),
# in the table's order, each once; of those ARGN lists where given.
function(chainsim_family_list out option)
  set(_names)
  string(REPLACE "," ";" _items "${${option}}")
  if(NOT _items)
    message(FATAL_ERROR "${option} is empty: all, cover, or a list of kernels/families.hpp's names")
  endif()
  foreach(_item IN LISTS _items)
    if(_item STREQUAL "all")
      list(APPEND _names ${CHAINSIM_ALL_FAMILIES})
    elseif(_item STREQUAL "cover")
      list(APPEND _names ${CHAINSIM_COVER_FAMILIES})
    elseif(_item IN_LIST CHAINSIM_ALL_FAMILIES)
      list(APPEND _names ${_item})
    else()
      string(REPLACE ";" ", " _all "${CHAINSIM_ALL_FAMILIES}")
      message(FATAL_ERROR "${option}: no family '${_item}' in kernels/families.hpp (all, cover, or of: ${_all})")
    endif()
  endforeach()
  set(_within ${CHAINSIM_ALL_FAMILIES})
  if(ARGN)
    set(_within ${ARGN})
  endif()
  set(_ordered)
  foreach(_family IN LISTS _within)
    if(_family IN_LIST _names)
      list(APPEND _ordered ${_family})
    endif()
  endforeach()
  set(${out} ${_ordered} PARENT_SCOPE)
endfunction()
chainsim_family_list(CHAINSIM_BUILT_FAMILIES CHAINSIM_FAMILIES)
chainsim_family_list(CHAINSIM_HOST_SPACE_BUILT_FAMILIES CHAINSIM_HOST_SPACE_FAMILIES ${CHAINSIM_BUILT_FAMILIES})
# CHAINSIM_PRECISIONS as a list in the order double, float, each once.
string(REPLACE "," ";" _precisions "${CHAINSIM_PRECISIONS}")
set(CHAINSIM_BUILT_PRECISIONS)
foreach(_precision IN LISTS _precisions)
  if(NOT _precision MATCHES "^(double|float)$")
    message(FATAL_ERROR "CHAINSIM_PRECISIONS: no precision '${_precision}' (double, float, or both: double,float)")
  endif()
endforeach()
foreach(_precision double float)
  string(TOUPPER ${_precision} _upper)
  set(CHAINSIM_BUILDS_${_upper} false)
  if(_precision IN_LIST _precisions)
    list(APPEND CHAINSIM_BUILT_PRECISIONS ${_precision})
    set(CHAINSIM_BUILDS_${_upper} true)
  endif()
endforeach()
if(NOT CHAINSIM_BUILT_PRECISIONS)
  message(FATAL_ERROR "CHAINSIM_PRECISIONS is empty: double, float, or both (double,float)")
endif()
# As C string lists for chainsim_families.hpp, each ending in nullptr (a list may be empty).
foreach(_list BUILT HOST_SPACE_BUILT)
  set(CHAINSIM_${_list}_FAMILY_NAMES)
  foreach(_family IN LISTS CHAINSIM_${_list}_FAMILIES)
    string(APPEND CHAINSIM_${_list}_FAMILY_NAMES "\"${_family}\", ")
  endforeach()
endforeach()
configure_file(cmake/chainsim_families.hpp.in ${PROJECT_BINARY_DIR}/generated/chainsim_families.hpp @ONLY)

# One unit per family and precision, or (CHAINSIM_KERNEL_UNITS=precision) one per precision for
# every family: the CUDA compile check's, where nvcc's start-up per unit would outweigh the
# kernels on 2 cores (cmake/cuda-compile-check.sh).
set(CHAINSIM_KERNEL_UNITS "family" CACHE STRING "kernel units: one per family and precision (family) or per precision")
set_property(CACHE CHAINSIM_KERNEL_UNITS PROPERTY STRINGS family precision)

# The units of one execution space, in generated/DIR: each built family's kernels per precision
# (FAMILIES_OUT; objects of CHAINSIM_KERNEL_OBJECTS instead where given) and the batches' host
# set-up per precision (BATCHES_OUT). configure_file rewrites only what changed.
function(chainsim_kernel_units families_out batches_out dir space built)
  set(_families)
  set(_batches)
  set(CHAINSIM_SPACE ${space})
  foreach(CHAINSIM_REAL IN LISTS CHAINSIM_BUILT_PRECISIONS)
    set(_all)
    foreach(_family IN LISTS ${built})
      set(_lines)
      foreach(_method Gear4 Gear6 Verlet)
        string(APPEND _lines "CHAINSIM_ADVANCE_FAMILY(${space}, ${CHAINSIM_REAL}, method::${_method}, "
                             "family_index(\"${_family}\"))\n")
      endforeach()
      string(APPEND _all "${_lines}")
      if(NOT CHAINSIM_KERNEL_UNITS STREQUAL "precision")
        set(CHAINSIM_UNIT_WHAT "family ${_family}")
        set(CHAINSIM_UNIT_INCLUDES "${CHAINSIM_FAMILY_INCLUDES_${_family}}")
        set(CHAINSIM_INSTANTIATIONS "${_lines}")
        set(_unit ${PROJECT_BINARY_DIR}/generated/${dir}/${_family}_${CHAINSIM_REAL}.cpp)
        configure_file(${PROJECT_SOURCE_DIR}/cmake/family_kernels.cpp.in ${_unit} @ONLY)
        list(APPEND _families ${_unit})
      endif()
    endforeach()
    if(CHAINSIM_KERNEL_UNITS STREQUAL "precision")
      set(CHAINSIM_UNIT_WHAT "every built family")
      set(CHAINSIM_UNIT_INCLUDES "#include \"kernels/force_law.hpp\"\n#include \"kernels/lattice_law.hpp\"\n")
      set(CHAINSIM_INSTANTIATIONS "${_all}")
      set(_unit ${PROJECT_BINARY_DIR}/generated/${dir}/families_${CHAINSIM_REAL}.cpp)
      configure_file(${PROJECT_SOURCE_DIR}/cmake/family_kernels.cpp.in ${_unit} @ONLY)
      list(APPEND _families ${_unit})
    endif()
    set(_unit ${PROJECT_BINARY_DIR}/generated/${dir}/batches_${CHAINSIM_REAL}.cpp)
    configure_file(${PROJECT_SOURCE_DIR}/cmake/batches.cpp.in ${_unit} @ONLY)
    list(APPEND _batches ${_unit})
  endforeach()
  set(${families_out} ${_families} PARENT_SCOPE)
  set(${batches_out} ${_batches} PARENT_SCOPE)
endfunction()

# Where a unit's object lies in CHAINSIM_KERNEL_OBJECTS (target TARGET).
function(chainsim_kernel_objects out target)
  set(_objects)
  foreach(_unit IN LISTS ARGN)
    file(RELATIVE_PATH _rel ${PROJECT_BINARY_DIR} ${_unit})
    set(_object ${CHAINSIM_KERNEL_OBJECTS}/CMakeFiles/${target}.dir/${_rel}.o)
    if(NOT EXISTS ${_object})
      message(FATAL_ERROR "CHAINSIM_KERNEL_OBJECTS: no ${_object} (build that directory first)")
    endif()
    list(APPEND _objects ${_object})
  endforeach()
  set(${out} ${_objects} PARENT_SCOPE)
endfunction()

# The build's own execution space: in chainsim_ensemble (the user binary holds these).
chainsim_kernel_units(CHAINSIM_FAMILY_UNITS CHAINSIM_BATCH_UNITS kernels ${CHAINSIM_EXECUTION_SPACE} CHAINSIM_BUILT_FAMILIES)
if(CHAINSIM_KERNEL_OBJECTS)
  chainsim_kernel_objects(CHAINSIM_FAMILY_UNITS chainsim_ensemble ${CHAINSIM_FAMILY_UNITS})
endif()
# Extra compiler options for these units only: the CUDA compile check asks nvcc for each kernel's
# registers and keeps its cubins (cmake/kernel-resources.py reads them).
set(CHAINSIM_KERNEL_UNIT_FLAGS "" CACHE STRING "extra compile options for the build space's family units")
if(CHAINSIM_KERNEL_UNIT_FLAGS AND NOT CHAINSIM_KERNEL_OBJECTS)
  set_source_files_properties(${CHAINSIM_FAMILY_UNITS} PROPERTIES COMPILE_OPTIONS "${CHAINSIM_KERNEL_UNIT_FLAGS}")
endif()
# The other host spaces of this Kokkos (Serial, which the kernel tests compare every backend
# with): in chainsim_host_spaces, which only the tests and the bench link.
set(CHAINSIM_HOST_SPACE_UNITS)
if(NOT CHAINSIM_DEVICE_KERNELS_ONLY AND CHAINSIM_HOST_SPACE_KERNELS)
  foreach(_backend serial openmp threads)
    string(TOUPPER ${_backend} _enable)
    if(_backend STREQUAL "threads" AND Kokkos_VERSION VERSION_LESS 4)
      set(_enable PTHREAD)
    endif()
    if(Kokkos_ENABLE_${_enable} AND NOT _backend STREQUAL CHAINSIM_BACKEND)
      chainsim_kernel_units(_families _batches kernels-${_backend} ${_space_${_backend}} CHAINSIM_HOST_SPACE_BUILT_FAMILIES)
      if(CHAINSIM_KERNEL_OBJECTS)
        chainsim_kernel_objects(_families chainsim_host_spaces ${_families})
      endif()
      list(APPEND CHAINSIM_HOST_SPACE_UNITS ${_families} ${_batches})
    endif()
  endforeach()
endif()

# The library, one target per layer of the flow (cmake/layers.txt; docs/architecture.md): each
# sees its own folder and, through the layers it links, those below; an include against the flow
# names a header its target does not see and fails to compile. A layer's folder reaches its target
# as a link in BUILD/layers/LAYER/, so that no target has src/ itself on its include path.
file(STRINGS cmake/layers.txt _layer_lines REGEX "^[a-z]")
set(CHAINSIM_LAYERS)
foreach(_line IN LISTS _layer_lines)
  string(REPLACE " " ";" _words "${_line}")
  list(POP_FRONT _words _layer)
  list(APPEND CHAINSIM_LAYERS ${_layer})
  set(CHAINSIM_LAYER_${_layer} ${_words})
endforeach()
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/cmake/layers.txt)
# The include directory of LAYER's target (in the build tree: its folder alone, as BUILD/layers/LAYER/LAYER).
function(chainsim_layer_view out layer)
  set(_folder ${PROJECT_SOURCE_DIR}/src/${layer})
  if(layer STREQUAL "kernels")
    set(_folder ${PROJECT_SOURCE_DIR}/kernels)
  endif()
  set(_view ${PROJECT_BINARY_DIR}/layers/${layer})
  file(MAKE_DIRECTORY ${_view})
  file(CREATE_LINK ${_folder} ${_view}/${layer} SYMBOLIC)  # replaces a stale one (a moved checkout)
  set(${out} ${_view} PARENT_SCOPE)
endfunction()
# chainsim_layer(LAYER KIND [SOURCES...]): the target chainsim_LAYER (KIND: STATIC or INTERFACE),
# linking the layers cmake/layers.txt puts it on. Installed as chainsim::LAYER.
function(chainsim_layer layer kind)
  if(NOT layer IN_LIST CHAINSIM_LAYERS)
    message(FATAL_ERROR "chainsim_layer: no layer '${layer}' in cmake/layers.txt")
  endif()
  set(_target chainsim_${layer})
  add_library(${_target} ${kind} ${ARGN})
  add_library(chainsim::${layer} ALIAS ${_target})
  set_target_properties(${_target} PROPERTIES EXPORT_NAME ${layer})
  set(_scope PUBLIC)
  if(kind STREQUAL "INTERFACE")
    set(_scope INTERFACE)
  else()
    chainsim_target_flags(${_target})
  endif()
  chainsim_layer_view(_view ${layer})
  # Installed (cmake/install.cmake): <chainsim/model/scene.hpp> from PREFIX/include; the headers'
  # own includes ("model/...", "kernels/...") from PREFIX/include/chainsim and, for the private
  # ones, PREFIX/include/chainsim/detail.
  target_include_directories(${_target} ${_scope} $<BUILD_INTERFACE:${_view}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/chainsim>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/chainsim/detail>)
  foreach(_below IN LISTS CHAINSIM_LAYER_${layer})
    target_link_libraries(${_target} ${_scope} chainsim_${_below})
  endforeach()
endfunction()

# common: below everything (the process, the revision, the build's generated headers, file kinds).
chainsim_layer(common STATIC src/common/file_kinds.cpp ${CHAINSIM_REVISION_CPP})
add_dependencies(chainsim_common chainsim_revision)
target_include_directories(chainsim_common PUBLIC $<BUILD_INTERFACE:${PROJECT_BINARY_DIR}/generated>)
target_link_libraries(chainsim_common PUBLIC fmt::fmt)
# kernels: device code, header-only; Kokkos alone.
chainsim_layer(kernels INTERFACE)
target_link_libraries(chainsim_kernels INTERFACE Kokkos::kokkos)
# model: the scene and the chain's physics; no Kokkos, no HDF5 (the files a scene names are read
# through the readers its caller gives, io/scene_files.hpp). toml++ is its own, header-only.
find_package(Threads REQUIRED)  # the scene parser's big stack (pthread)
# The scene: its TOML layer, sweeps, section readers and checks (CHAINSIM_SCENE_SOURCES, which the
# fuzzer compiles too); the chain's physics beside them.
set(CHAINSIM_SCENE_SOURCES
  src/model/scene.cpp
  src/model/scene_toml.cpp
  src/model/scene_sweep.cpp
  src/model/scene_models.cpp
  src/model/scene_profile.cpp
  src/model/scene_initial.cpp
  src/model/scene_damping_drive.cpp
  src/model/scene_checks.cpp
  src/model/scene_run.cpp
  src/model/scene_observe.cpp
)
chainsim_layer(model STATIC
  ${CHAINSIM_SCENE_SOURCES}
  src/model/chain.cpp
  src/model/time_scales.cpp
  src/model/profile.cpp
  src/model/state_file.cpp
  src/model/pulsedyn.cpp
)
target_include_directories(chainsim_model PRIVATE ${TOMLPLUSPLUS_INCLUDE_DIR})
target_link_libraries(chainsim_model PRIVATE Threads::Threads)
# ensemble: batches, the build space's kernel units, the run.
chainsim_layer(ensemble STATIC
  src/ensemble/run.cpp
  src/ensemble/series.cpp
  src/ensemble/footprint.cpp
  src/ensemble/host_batch.cpp
  ${CHAINSIM_FAMILY_UNITS}
  ${CHAINSIM_BATCH_UNITS}
)
# io: the results file (HDF5), the files of a run, the readers of a scene's files.
chainsim_layer(io STATIC
  src/io/hdf5_handles.cpp
  src/io/profile_file.cpp
  src/io/scene_files.cpp
  src/io/results_schema.cpp
  src/io/results_writer.cpp
  src/io/results_reader.cpp
  src/io/checkpoint_digest.cpp
  src/io/collective_writer.cpp
  src/io/posix_files.cpp
  src/io/isolated_reader.cpp
  src/io/output_files.cpp
)
target_link_libraries(chainsim_io PUBLIC HDF5::HDF5 ZLIB::ZLIB)
if(CHAINSIM_ENABLE_MPI)
  target_link_libraries(chainsim_io PUBLIC MPI::MPI_CXX)  # the parallel hdf5.h includes mpi.h
endif()
# analysis: what the results mean, and its /analysis group.
chainsim_layer(analysis STATIC
  src/analysis/info.cpp
  src/analysis/fit.cpp
  src/analysis/asymptote.cpp
  src/analysis/depth.cpp
  src/analysis/analysis.cpp
  src/analysis/model_analysis.cpp
  src/analysis/analysis_file.cpp
  src/analysis/model_analysis_file.cpp
)
# parallel: MPI ranks sharing an ensemble (MPI builds; elsewhere its headers only, unused).
if(CHAINSIM_ENABLE_MPI)
  chainsim_layer(parallel STATIC src/parallel/mpi_run.cpp)
  target_link_libraries(chainsim_parallel PUBLIC MPI::MPI_CXX)
else()
  chainsim_layer(parallel INTERFACE)
endif()
set(CHAINSIM_LAYER_TARGETS chainsim_common chainsim_kernels chainsim_model chainsim_ensemble chainsim_io
                           chainsim_analysis chainsim_parallel)

# chainsim::core, every layer: what an installed consumer, the tests and the bench link. Its
# build-tree include path is all of src/ (the tests and the bench include any layer).
add_library(chainsim_core INTERFACE)
add_library(chainsim::core ALIAS chainsim_core)
set_target_properties(chainsim_core PROPERTIES EXPORT_NAME core)
target_include_directories(chainsim_core INTERFACE
  $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/src> $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/chainsim>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/chainsim/detail>)
target_link_libraries(chainsim_core INTERFACE ${CHAINSIM_LAYER_TARGETS})
# nvcc's front end cannot parse toml++ 3.3's headers (generic lambdas in table::for_each); the scene's
# files have no device code, so nvcc_wrapper hands them to the host compiler alone.
if(CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper")
  set_source_files_properties(${CHAINSIM_SCENE_SOURCES} src/model/pulsedyn.cpp PROPERTIES COMPILE_OPTIONS --host-only)
endif()

# The other host spaces' kernels and run_scene_on, for the tests and the bench.
add_library(chainsim_host_spaces STATIC src/ensemble/run_on.cpp ${CHAINSIM_HOST_SPACE_UNITS})
target_link_libraries(chainsim_host_spaces PUBLIC chainsim_core)
chainsim_target_flags(chainsim_host_spaces)

# The generated kernel units parse Kokkos from a precompiled header: that parse was about 2 s of
# the 8 s each unit takes with g++ (-fsyntax-only against a full compile), and the objects are
# byte for byte the same. (Not kernels/advance.hpp too: a batch unit would then instantiate the
# kernels it only declares.) The other sources of these targets do without it. Not for
# nvcc (no precompiled headers), nor where the units are another build's objects.
option(CHAINSIM_PRECOMPILED_KERNELS "the kernel units (and the test files) parse Kokkos once, from a precompiled header" ON)
set(CHAINSIM_PRECOMPILE OFF)  # where precompiled headers work: g++ and clang, not nvcc
if(CHAINSIM_PRECOMPILED_KERNELS AND NOT CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper" AND
   CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(CHAINSIM_PRECOMPILE ON)
endif()
function(chainsim_precompiled_kernels target)
  get_target_property(_sources ${target} SOURCES)
  set(_with)
  foreach(_source IN LISTS _sources)
    if(_source IN_LIST ARGN AND _source MATCHES "\\.cpp$")
      list(APPEND _with ${_source})
    else()
      set_source_files_properties(${_source} TARGET_DIRECTORY ${target} PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
    endif()
  endforeach()
  if(_with)
    target_precompile_headers(${target} PRIVATE <Kokkos_Core.hpp>)
  endif()
endfunction()
if(CHAINSIM_PRECOMPILE)
  chainsim_precompiled_kernels(chainsim_ensemble ${CHAINSIM_FAMILY_UNITS} ${CHAINSIM_BATCH_UNITS})
  chainsim_precompiled_kernels(chainsim_host_spaces ${CHAINSIM_HOST_SPACE_UNITS})
endif()

# The user binary: the subcommands (`chainsim bench` runs chainsim-bench, beside it).
# It is the cli layer: its folder, and the layers below through chainsim_parallel.
add_executable(chainsim src/cli/main.cpp src/cli/cli.cpp src/cli/analysis_cli.cpp src/cli/tradeoff.cpp
                        src/cli/bench_forward.cpp src/cli/plots.cpp src/cli/schema_cli.cpp src/cli/pulsedyn_cli.cpp)
chainsim_layer_view(_cli_view cli)
target_include_directories(chainsim PRIVATE ${_cli_view})
foreach(_below IN LISTS CHAINSIM_LAYER_cli)
  target_link_libraries(chainsim PRIVATE chainsim_${_below})
endforeach()
chainsim_target_flags(chainsim)
if(TARGET CLI11::CLI11)
  target_link_libraries(chainsim PRIVATE CLI11::CLI11)
endif()

# The host layers above the kernels' (model, io, analysis) and the CLI each compile as one unit
# (CMake's unity build): their files parse toml++, HDF5, fmt, CLI11 and Kokkos once per target
# instead of once per file, which halves these targets' compile time. A name in an anonymous
# namespace must then be unique within its target (the build says so where it is not). OFF
# compiles each file alone: an edit to one recompiles it, not its target. Not for nvcc, which
# must pass the scene's files to the host compiler alone (above).
option(CHAINSIM_UNITY_HOST "compile each host layer (model, io, analysis, cli), the bench and each test folder as one unit" ON)
if(CHAINSIM_UNITY_HOST AND NOT CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper")
  set_target_properties(chainsim_model chainsim_io chainsim_analysis chainsim PROPERTIES UNITY_BUILD ON
                                                                                      UNITY_BUILD_BATCH_SIZE 0)
endif()

# The bench: its own binary (plain-loop baselines, measurement), src/bench/; it measures Serial too.
if(CHAINSIM_HOST_SPACE_KERNELS)
  add_subdirectory(src/bench)
endif()

# Plot scripts and scenes, found by the binaries relative to themselves (src/common/share_files.hpp):
# copied to share/chainsim of the build tree here, installed to PREFIX/share/chainsim.
file(GLOB CHAINSIM_SHARE_FILES CONFIGURE_DEPENDS runs/*.py runs/*.toml)
foreach(_f IN LISTS CHAINSIM_SHARE_FILES)
  get_filename_component(_name "${_f}" NAME)
  configure_file("${_f}" "${PROJECT_BINARY_DIR}/share/chainsim/${_name}" COPYONLY)
endforeach()

# The Python package (python/chainsim): copied to BUILD/python, where the plot scripts of
# BUILD/share/chainsim find it, with located.json naming the binary beside it.
file(GLOB CHAINSIM_PYTHON_FILES CONFIGURE_DEPENDS python/chainsim/*.py)
foreach(_f IN LISTS CHAINSIM_PYTHON_FILES)
  get_filename_component(_name "${_f}" NAME)
  configure_file("${_f}" "${PROJECT_BINARY_DIR}/python/chainsim/${_name}" COPYONLY)
endforeach()
file(WRITE "${PROJECT_BINARY_DIR}/python/chainsim/located.json" "{\"binary\": \"../../chainsim\"}\n")

if(CHAINSIM_BUILD_TESTS)
  find_package(Catch2 2.13 REQUIRED)
  include(CTest)
  include(Catch)
  # tests/ is grouped like src/: unit, kernels, physics, io, cli (each a ctest label), plus mpi and
  # fuzz (their own scripts). One binary; each file's cases are found by their filename tag.
  set(CHAINSIM_TEST_FOLDERS "unit;kernels;physics;io;cli" CACHE STRING
      "the test folders built into chainsim_tests (asan-host: the host code's, unit;io;cli)")
  set(CHAINSIM_TEST_SOURCES)
  foreach(_folder ${CHAINSIM_TEST_FOLDERS})
    file(GLOB _sources CONFIGURE_DEPENDS tests/${_folder}/test_*.cpp)
    list(APPEND CHAINSIM_TEST_SOURCES ${_sources})
  endforeach()
  add_executable(chainsim_tests tests/main.cpp ${CHAINSIM_TEST_SOURCES})
  # main.cpp holds Catch2's runner, the suite's slowest unit (56 s at -O3 on 2 cores, CI): its
  # speed is not what the tests measure, so it is compiled without optimisation (about half), and
  # without the sanitizers, which check our code, not Catch2's (asan-host: 23.5 s of CPU, 12.0 s).
  if(CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
    set_source_files_properties(tests/main.cpp PROPERTIES COMPILE_OPTIONS "-O0;-fno-sanitize=all")
  endif()
  target_include_directories(chainsim_tests PRIVATE tests)
  # Every test file parses Catch2 and Kokkos: once, from a precompiled header (not main.cpp,
  # Catch2's runner, compiled with its own options above).
  if(CHAINSIM_PRECOMPILE)
    target_precompile_headers(chainsim_tests PRIVATE <catch2/catch.hpp> <Kokkos_Core.hpp>)
    set_source_files_properties(tests/main.cpp TARGET_DIRECTORY chainsim_tests PROPERTIES SKIP_PRECOMPILE_HEADERS ON)
  endif()
  # One unit per test folder (CHAINSIM_UNITY_HOST): the files of a folder share their Kokkos,
  # Catch2 and HDF5 instantiations, which the optimiser otherwise compiles once per file (five
  # physics files: 16.9 s alone, 7.0 s as one unit). main.cpp stays alone (no group). Under nvcc
  # the kernels folder only, whose files hold the device code (and no toml++, which nvcc cannot
  # parse: the other folders' files may include the scene's headers).
  if(CHAINSIM_UNITY_HOST)
    set_target_properties(chainsim_tests PROPERTIES UNITY_BUILD ON UNITY_BUILD_MODE GROUP)
    foreach(_source ${CHAINSIM_TEST_SOURCES})
      get_filename_component(_folder ${_source} DIRECTORY)
      get_filename_component(_folder ${_folder} NAME)
      if(_folder STREQUAL "kernels" OR NOT CMAKE_CXX_COMPILER MATCHES "nvcc_wrapper")
        set_source_files_properties(${_source} TARGET_DIRECTORY chainsim_tests PROPERTIES UNITY_GROUP tests_${_folder})
      endif()
    endforeach()
  endif()
  target_link_libraries(chainsim_tests PRIVATE chainsim_host_spaces Catch2::Catch2)
  chainsim_target_flags(chainsim_tests)
  target_compile_definitions(chainsim_tests PRIVATE
    CHAINSIM_SOURCE_DIR="${PROJECT_SOURCE_DIR}" CHAINSIM_BINARY="$<TARGET_FILE:chainsim>")
  # The tests run the CLI, and the cli cases the bench's binary too. Under Ninja that orders
  # their link only (LINK_DEPENDS): add_dependencies would hold every test object until those
  # binaries link, leaving a core idle for ~40 s of CI's test stage on 2 cores while the last of
  # them compiles alone. Other generators need the target order. Not in the compile-only build.
  if(NOT CHAINSIM_KOKKOS_SOURCE)
    set(_tests_run chainsim)
    if("cli" IN_LIST CHAINSIM_TEST_FOLDERS AND TARGET chainsim-bench)
      list(APPEND _tests_run chainsim-bench)
    endif()
    foreach(_binary IN LISTS _tests_run)
      if(CMAKE_GENERATOR MATCHES "Ninja")
        set_property(TARGET chainsim_tests APPEND PROPERTY LINK_DEPENDS $<TARGET_FILE:${_binary}>)
      else()
        add_dependencies(chainsim_tests ${_binary})
      endif()
    endforeach()
  endif()
  # Every case gets its folder's label and a timeout: a hang fails, it never stalls CI. The
  # longest case takes ~15 s on 2 quiet cores; the limits leave room for a loaded machine and
  # the ASan build (several times slower).
  set(_timeout_unit 120)
  set(_timeout_kernels 300)
  set(_timeout_physics 300)
  set(_timeout_io 400)
  set(_timeout_cli 600)
  # ctest -j: a case takes one of its slots, the cli cases two (alone on 2 cores): they time a
  # chainsim process (a signal mid-run, a timeout, a reader that stalls) that a second case beside
  # it would slow.
  # The longest cases start first (COST; a clean build has no ctest timings of its own yet):
  # the io folder's (corrupt files, signals: two minutes under ASan), then the rest beside them.
  foreach(_folder unit kernels physics io cli)
    set(_processors_${_folder} 1)
    set(_cost_${_folder} 0)
  endforeach()
  set(_processors_cli 2)
  set(_cost_io 10)
  set(_seen_names)
  foreach(_source ${CHAINSIM_TEST_SOURCES})
    get_filename_component(_name ${_source} NAME_WE)
    get_filename_component(_folder ${_source} DIRECTORY)
    get_filename_component(_folder ${_folder} NAME)
    if(_name IN_LIST _seen_names)
      message(FATAL_ERROR "tests/*/${_name}.cpp twice: test file names must be unique (-# tags them by name)")
    endif()
    list(APPEND _seen_names ${_name})
    # -# tags each case with its file name ([#test_scene]); the spec picks this file's cases.
    # --warn NoTests: a name ctest mangles (it splits at ";") fails instead of passing empty.
    # SKIP_RETURN_CODE: a case that cannot run here reports as skipped (tests/skip.hpp).
    catch_discover_tests(chainsim_tests TEST_SPEC "-#" "[#${_name}]" EXTRA_ARGS --warn NoTests
                         PROPERTIES LABELS ${_folder} TIMEOUT ${_timeout_${_folder}} ENVIRONMENT "OMP_PROC_BIND=false"
                                    PROCESSORS ${_processors_${_folder}} COST ${_cost_${_folder}}
                                    SKIP_RETURN_CODE 77)
  endforeach()
  # The kernel cases once more at 3 threads (2 is the suite's default): a reduction or a window
  # update that depends on how the work is split shows as a difference from Serial. Not the
  # instances on Serial itself (index 0 of tests/execution_spaces.hpp's list): no threads there.
  foreach(_name test_kernels test_observers test_chain_kernels)
    if(_name IN_LIST _seen_names AND CHAINSIM_KERNELS_ON_SERIAL)
      # (--order decl, the default, only makes its argument hash differ from the call above.)
      catch_discover_tests(chainsim_tests TEST_SPEC "-#" "[#${_name}]~*ExecutionSpaces - 0"
                           EXTRA_ARGS --warn NoTests --order decl TEST_SUFFIX " (3 threads)"
                           PROPERTIES LABELS kernels TIMEOUT ${_timeout_kernels} ENVIRONMENT "OMP_NUM_THREADS=3"
                           SKIP_RETURN_CODE 77)
    endif()
  endforeach()

  # Every public header compiles on its own (each included first, twice, in a file of its own),
  # with its layer's include path and libraries alone (the binaries' folders, cli and bench, with
  # chainsim::core's). Not part of `all` (about 20 compiles of Kokkos headers): CI builds it, or
  # cmake --build build/openmp --target headers_self_contained.
  file(GLOB_RECURSE _headers RELATIVE ${PROJECT_SOURCE_DIR} CONFIGURE_DEPENDS src/*.hpp kernels/*.hpp)
  if(NOT CHAINSIM_ENABLE_MPI)  # src/parallel is MPI's (mpi.h): compiled only in MPI builds
    list(FILTER _headers EXCLUDE REGEX "^src/parallel/")
  endif()
  set(_header_layers)
  foreach(_header ${_headers})
    string(REGEX REPLACE "^src/([a-z_]+)/.*" "\\1" _layer "${_header}")
    string(REGEX REPLACE "^kernels/.*" "kernels" _layer "${_layer}")
    if(NOT _layer IN_LIST CHAINSIM_LAYERS)
      message(FATAL_ERROR "${_header}: in no layer of cmake/layers.txt")
    endif()
    list(APPEND _header_layers ${_layer})
    string(MAKE_C_IDENTIFIER ${_header} _id)
    set(_file ${PROJECT_BINARY_DIR}/headers_self_contained/${_id}.cpp)
    string(REGEX REPLACE "^src/" "" _seen_as "${_header}")  # as its layer's target sees it
    set(_text "#include \"${_seen_as}\"\n#include \"${_seen_as}\"\n")
    if(EXISTS ${_file})
      file(READ ${_file} _old)
    endif()
    if(NOT EXISTS ${_file} OR NOT _old STREQUAL _text)
      file(WRITE ${_file} "${_text}")
    endif()
    list(APPEND _header_files_${_layer} ${_file})
  endforeach()
  add_custom_target(headers_self_contained)
  list(REMOVE_DUPLICATES _header_layers)
  foreach(_layer IN LISTS _header_layers)
    set(_target headers_self_contained_${_layer})
    add_library(${_target} OBJECT EXCLUDE_FROM_ALL ${_header_files_${_layer}})
    if(TARGET chainsim_${_layer})
      target_link_libraries(${_target} PRIVATE chainsim_${_layer})
    else()
      target_link_libraries(${_target} PRIVATE chainsim_core)
    endif()
    if(_layer STREQUAL "model")
      target_include_directories(${_target} PRIVATE ${TOMLPLUSPLUS_INCLUDE_DIR})
    endif()
    add_dependencies(headers_self_contained ${_target})
  endforeach()
  # Configure-time checks: a preset whose backend this build's Kokkos lacks stops with one line.
  if(NOT CHAINSIM_KOKKOS_SOURCE AND CHAINSIM_BACKEND MATCHES "^(openmp|serial)$")
    add_test(NAME cmake_backend_missing
             COMMAND ${PROJECT_SOURCE_DIR}/tests/cmake/backend_missing.sh ${PROJECT_SOURCE_DIR} ${Kokkos_DIR}
                     ${PROJECT_BINARY_DIR}/cmake-test/backend_missing)
    set_tests_properties(cmake_backend_missing PROPERTIES LABELS cmake TIMEOUT 120)
  endif()
  # The shell commands of README.md and docs/*.md, run with this build's chainsim (docs/README.md:
  # `sh` blocks, each page's in order in a fresh directory, 180 s a block: a guard against a hang,
  # not a speed test, on machines up to 2.5x apart and beside the other cases). Host builds with every
  # kernel family in both precisions only: the docs run every model, and a CUDA build's suite runs
  # on the device.
  if(NOT CHAINSIM_KOKKOS_SOURCE AND CHAINSIM_PYTHON AND CHAINSIM_FAMILIES STREQUAL "all" AND CHAINSIM_BUILDS_FLOAT
     AND CHAINSIM_BUILDS_DOUBLE
     AND CHAINSIM_BACKEND MATCHES "^(openmp|serial|threads)$")
    set(_doc_block_timeout 180)
    if(CMAKE_CXX_FLAGS MATCHES "fsanitize")  # the asan presets run several times slower
      set(_doc_block_timeout 600)
    endif()
    add_test(NAME docs_commands
             COMMAND ${CHAINSIM_PYTHON} ${PROJECT_SOURCE_DIR}/tests/docs/run_doc_commands.py
                     --build ${PROJECT_BINARY_DIR} --timeout ${_doc_block_timeout})
    # (the suite's longest case: first, beside the others)
    set_tests_properties(docs_commands PROPERTIES LABELS docs TIMEOUT 1200 ENVIRONMENT "OMP_PROC_BIND=false" COST 1000)
  endif()
endif()

if(CHAINSIM_ENABLE_MPI)
  # mpirun runs of tests/mpi/*.toml against the single-process run of the same scene (h5diff).
  enable_testing()
  find_program(CHAINSIM_H5DIFF h5diff REQUIRED)
  set(_mpi_check ${PROJECT_SOURCE_DIR}/tests/mpi/compare.sh)
  foreach(_case np2:2:ensemble np3:3:ensemble more_ranks_than_members:3:two unstable_member:2:unstable)
    string(REPLACE ":" ";" _c "${_case}")
    list(GET _c 0 _name)
    list(GET _c 1 _np)
    list(GET _c 2 _scene)
    add_test(NAME mpi_${_name}
             COMMAND ${_mpi_check} ${MPIEXEC_EXECUTABLE} ${_np} $<TARGET_FILE:chainsim> ${CHAINSIM_H5DIFF}
                     ${PROJECT_SOURCE_DIR}/tests/mpi/${_scene}.toml ${PROJECT_BINARY_DIR}/mpi-test/${_name})
    set_tests_properties(mpi_${_name} PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OMP_PROC_BIND=false" TIMEOUT 120 LABELS mpi)
  endforeach()
  add_test(NAME mpi_checkpoint_resume
           COMMAND ${PROJECT_SOURCE_DIR}/tests/mpi/resume.sh ${MPIEXEC_EXECUTABLE} 2 $<TARGET_FILE:chainsim> ${CHAINSIM_H5DIFF}
                   ${PROJECT_SOURCE_DIR}/tests/mpi/resume.toml ${PROJECT_BINARY_DIR}/mpi-test/resume)
  set_tests_properties(mpi_checkpoint_resume PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OMP_PROC_BIND=false" TIMEOUT 180 LABELS mpi)
  add_test(NAME mpi_wall_checkpoint_resume
           COMMAND ${PROJECT_SOURCE_DIR}/tests/mpi/resume.sh ${MPIEXEC_EXECUTABLE} 2 $<TARGET_FILE:chainsim> ${CHAINSIM_H5DIFF}
                   ${PROJECT_SOURCE_DIR}/tests/mpi/resume_wall.toml ${PROJECT_BINARY_DIR}/mpi-test/resume_wall)
  set_tests_properties(mpi_wall_checkpoint_resume PROPERTIES ENVIRONMENT "OMP_NUM_THREADS=1;OMP_PROC_BIND=false" TIMEOUT 180 LABELS mpi)
  add_test(NAME mpi_write_error
           COMMAND ${PROJECT_SOURCE_DIR}/tests/mpi/write_error.sh ${MPIEXEC_EXECUTABLE} 3 $<TARGET_FILE:chainsim>
                   ${CHAINSIM_H5DIFF} ${PROJECT_BINARY_DIR}/mpi-test/write_error ${PROJECT_SOURCE_DIR}/tests/mpi)
  set_tests_properties(mpi_write_error PROPERTIES TIMEOUT 400 LABELS mpi)
endif()

if(NOT CHAINSIM_KOKKOS_SOURCE)  # the compile-only build has Kokkos as a subproject: nothing to install
  include(cmake/install.cmake)
endif()
include(cmake/summary.cmake)
