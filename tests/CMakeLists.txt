find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per folder (tests/<folder>/*_test.cpp -> test_<folder>): the folders
# mirror include/tubempc/, and one binary per folder keeps link times sane on 2 cores.
file(GLOB TEST_DIRS LIST_DIRECTORIES true RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} CONFIGURE_DEPENDS *)
foreach(dir ${TEST_DIRS})
  if(IS_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/${dir})
    file(GLOB srcs CONFIGURE_DEPENDS ${dir}/*_test.cpp)
    if(srcs)
      add_executable(test_${dir} ${srcs} alloc_counter.cpp alloc_counter_test.cpp)
      # The allocation counter (alloc_counter.hpp) sees the C allocator through the linker.
      target_link_options(test_${dir} PRIVATE
        -Wl,--wrap=malloc,--wrap=calloc,--wrap=realloc,--wrap=free
        -Wl,--wrap=aligned_alloc,--wrap=posix_memalign)
      target_link_libraries(test_${dir} PRIVATE tubempc GTest::gtest GTest::gtest_main
                                                nlohmann_json::nlohmann_json)
      if(TARGET PkgConfig::IPOPT)
        target_link_libraries(test_${dir} PRIVATE PkgConfig::IPOPT)
      endif()
      target_include_directories(test_${dir} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
      target_compile_definitions(test_${dir} PRIVATE
        TUBEMPC_APP_PATH="$<TARGET_FILE:tubempc_app>"
        TUBEMPC_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
      add_dependencies(test_${dir} tubempc_app)
      gtest_discover_tests(test_${dir} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 1200)
    endif()
  endif()
endforeach()
