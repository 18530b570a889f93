# `cmake --install BUILD --prefix P`: the binaries (P/bin), the library chainsim::core with its
# headers (P/include/chainsim, by folder as in the tree), the plot scripts and scenes
# (P/share/chainsim, found by the binaries relative to themselves), and the package config
# (P/lib/cmake/chainsim) so that another project writes find_package(chainsim) (tests/consumer).
include(CMakePackageConfigHelpers)
set(CHAINSIM_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/chainsim)

install(TARGETS chainsim chainsim-bench RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS chainsim_core EXPORT chainsimTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY src/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim
        FILES_MATCHING PATTERN "*.hpp" PATTERN "bench" EXCLUDE PATTERN "cli" EXCLUDE)
install(DIRECTORY kernels DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim FILES_MATCHING PATTERN "*.hpp")
install(FILES ${PROJECT_BINARY_DIR}/generated/chainsim_config.hpp ${PROJECT_BINARY_DIR}/generated/chainsim_families.hpp
        DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/chainsim)
install(FILES ${CHAINSIM_SHARE_FILES} DESTINATION ${CMAKE_INSTALL_DATADIR}/chainsim)

install(EXPORT chainsimTargets NAMESPACE chainsim:: DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
configure_package_config_file(cmake/chainsimConfig.cmake.in ${PROJECT_BINARY_DIR}/chainsimConfig.cmake
                              INSTALL_DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/chainsimConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/chainsimConfig.cmake ${PROJECT_BINARY_DIR}/chainsimConfigVersion.cmake
        DESTINATION ${CHAINSIM_INSTALL_CMAKEDIR})
