# Install rules and the exported CMake package (docs/packaging.md):
#   find_package(sharp 0.1 CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE sharp::sharp)      # the library (core/)
#   target_link_libraries(app PRIVATE sharp::platform)   # optional: POSIX clock, log, files, worker pool
# Layout under the prefix: include/sharp/** (C++ and the C API, sharp/c/sharp.h),
# include/sharp_platform/*.h, lib/libsharp_core.a, lib/libsharp_platform.a,
# lib/cmake/sharp/ (config, version, targets), bin/sharp_wcet (SHARP_BUILD_TOOLS).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SHARP_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/sharp CACHE STRING
    "Where sharpConfig.cmake is installed, relative to the prefix")

install(TARGETS sharp_core sharp_platform EXPORT sharpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
        INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
# Public headers only: core/src/ (kernels, dispatch) stays behind the library boundary.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/core/sharp DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")
install(DIRECTORY ${PROJECT_SOURCE_DIR}/platform/sharp_platform DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        FILES_MATCHING PATTERN "*.h")
# The on-target tools (sharp_wcet) where they are built: bin/.
if(SHARP_BUILD_TOOLS)
  install(TARGETS sharp_wcet RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
endif()
install(EXPORT sharpTargets NAMESPACE sharp:: DESTINATION ${SHARP_INSTALL_CMAKEDIR})

configure_package_config_file(${CMAKE_CURRENT_LIST_DIR}/sharpConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/sharpConfig.cmake
                              INSTALL_DESTINATION ${SHARP_INSTALL_CMAKEDIR})
# 0.x: a minor version may change the API, so only the same minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sharpConfigVersion.cmake
                                 VERSION ${SHARP_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/sharpConfig.cmake ${PROJECT_BINARY_DIR}/sharpConfigVersion.cmake
        DESTINATION ${SHARP_INSTALL_CMAKEDIR})
