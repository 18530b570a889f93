# `cmake --install BUILD --prefix P`: the binaries (P/bin), the library chainsim::core (one static
# library per layer, chainsim::model and so on, which it links) with its headers, the plot scripts and scenes (P/share/chainsim, found by the binaries
# relative to themselves), and the package config (P/lib/cmake/chainsim) so that another project
# writes find_package(chainsim) (tests/consumer).
include(CMakePackageConfigHelpers)
set(CHAINSIM_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/chainsim)

install(TARGETS chainsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
if(TARGET chainsim-bench)  # not without the host spaces' kernels (CHAINSIM_HOST_SPACE_KERNELS)
  install(TARGETS chainsim-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(TARGETS chainsim_core ${CHAINSIM_LAYER_TARGETS} EXPORT chainsimTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
# The headers, as Kokkos and ArborX install theirs: the API at P/include/chainsim/LAYER/ (what
# a program includes as <chainsim/...>: loading a scene, running it, reading and writing results,
# the analysis), everything else (the kernels, the batches, the TOML and HDF5 layers) under
# P/include/chainsim/detail/, there for the public headers' templates, not for use. The public
# set is closed: its headers include only each other (cmake/consumer-check.sh compiles each alone
# with detail/ off the include path).
set(CHAINSIM_PUBLIC_HEADERS
    model/scene.hpp model/scene_files.hpp model/state_file.hpp ensemble/run.hpp ensemble/results.hpp
    io/scene_files.hpp io/results_reader.hpp io/results_writer.hpp io/results_schema.hpp io/checkpoint_digest.hpp
    analysis/analysis.hpp analysis/info.hpp analysis/asymptote.hpp analysis/depth.hpp analysis/fit.hpp
    analysis/model_analysis.hpp)
file(GLOB_RECURSE _headers RELATIVE ${PROJECT_SOURCE_DIR}/src ${PROJECT_SOURCE_DIR}/src/*.hpp)
file(GLOB_RECURSE _kernel_headers RELATIVE ${PROJECT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/kernels/*.hpp)
foreach(_header IN LISTS _headers _kernel_headers)
  if(_header MATCHES "^(bench|cli)/")
    continue()
  endif()
  set(_file ${PROJECT_SOURCE_DIR}/src/${_header})
  if(_header MATCHES "^kernels/")
    set(_file ${PROJECT_SOURCE_DIR}/${_header})
  endif()
  get_filename_component(_folder ${_header} DIRECTORY)
  if(_header IN_LIST CHAINSIM_PUBLIC_HEADERS)
    install(FILES ${_file} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim/${_folder})
  else()
    install(FILES ${_file} DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim/detail/${_folder})
  endif()
endforeach()
install(FILES ${PROJECT_BINARY_DIR}/generated/chainsim_config.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim)
install(FILES ${PROJECT_BINARY_DIR}/generated/chainsim_families.hpp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim/detail)
install(FILES ${CHAINSIM_SHARE_FILES} DESTINATION ${CMAKE_INSTALL_DATADIR}/chainsim)

# The Python package, where this prefix's interpreter looks (Debian's python3 reads
# PREFIX/lib/python3.X/dist-packages for /usr and /usr/local; elsewhere PYTHONPATH names it), with
# the installed binary's place and schema beside it.
if(NOT CHAINSIM_PYTHON_INSTALL_DIR)
  set(_py_version 3)
  if(CHAINSIM_PYTHON)
    execute_process(COMMAND ${CHAINSIM_PYTHON} -c "import sys; print('%d.%d' % sys.version_info[:2])"
                    OUTPUT_VARIABLE _py_version OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
  endif()
  set(CHAINSIM_PYTHON_INSTALL_DIR "${CMAKE_INSTALL_LIBDIR}/python${_py_version}/dist-packages")
endif()
set(CHAINSIM_PYTHON_INSTALL_DIR "${CHAINSIM_PYTHON_INSTALL_DIR}" CACHE STRING
    "where cmake --install puts the Python package chainsim, relative to the prefix")
install(FILES ${CHAINSIM_PYTHON_FILES} DESTINATION ${CHAINSIM_PYTHON_INSTALL_DIR}/chainsim)
file(RELATIVE_PATH _py_to_bin "/p/${CHAINSIM_PYTHON_INSTALL_DIR}/chainsim" "/p/${CMAKE_INSTALL_BINDIR}/chainsim")
install(CODE "
  set(_pkg \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CHAINSIM_PYTHON_INSTALL_DIR}/chainsim\")
  file(WRITE \"\${_pkg}/located.json\" \"{\\\"binary\\\": \\\"${_py_to_bin}\\\"}\\n\")
  execute_process(COMMAND \"\$ENV{DESTDIR}\${CMAKE_INSTALL_PREFIX}/${CMAKE_INSTALL_BINDIR}/chainsim\" schema --json
                  OUTPUT_FILE \"\${_pkg}/schema.json\" RESULT_VARIABLE _rc)
  if(NOT _rc EQUAL 0)
    message(FATAL_ERROR \"chainsim schema --json failed (\${_rc}): the Python package needs its schema\")
  endif()
")

install(EXPORT chainsimTargets NAMESPACE chainsim:: DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/chainsimConfig.cmake.in ${PROJECT_BINARY_DIR}/chainsimConfig.cmake
                              INSTALL_DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/chainsimConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/chainsimConfig.cmake ${PROJECT_BINARY_DIR}/chainsimConfigVersion.cmake
        DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
