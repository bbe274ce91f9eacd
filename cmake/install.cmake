# `cmake --install`: headers, the three libraries, the program, and the CMake package
# (find_package(tubempc), docs/install.md).
include(CMakePackageConfigHelpers)
set(TUBEMPC_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/tubempc)

install(TARGETS tubempc_core tubempc_validate tubempc_scenario EXPORT tubempcTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS tubempc_app RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The program's own headers (app/: CLI11) are not part of the package.
install(DIRECTORY include/tubempc DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
        PATTERN "app" EXCLUDE)
install(DIRECTORY models/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/tubempc/models
        FILES_MATCHING PATTERN "*.hpp")
install(EXPORT tubempcTargets NAMESPACE tubempc:: DESTINATION ${TUBEMPC_CMAKE_DIR})

set(TUBEMPC_PACKAGE_WITH_IPOPT ${TUBEMPC_WITH_IPOPT})
configure_package_config_file(cmake/tubempcConfig.cmake.in
                              ${CMAKE_CURRENT_BINARY_DIR}/tubempcConfig.cmake
                              INSTALL_DESTINATION ${TUBEMPC_CMAKE_DIR})
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/tubempcConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/tubempcConfig.cmake
              ${CMAKE_CURRENT_BINARY_DIR}/tubempcConfigVersion.cmake
        DESTINATION ${TUBEMPC_CMAKE_DIR})
