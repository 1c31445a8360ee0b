cmake_minimum_required(VERSION 3.20)
project(hairref VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Floating-point rule N2: no fast-math, no implicit contraction. Rule N8: baseline ISA only.
set(HAIRREF_FP_FLAGS "-ffp-contract=off -fno-fast-math")
set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} ${HAIRREF_FP_FLAGS} -Wall -Wextra -Wpedantic -Wno-missing-field-initializers")
# -O3 adds vectorization of independent per-element loops; without fast-math GCC never
# reassociates, so the bits are those of -O2 (docs/floating-point.md, rule N2).
set(CMAKE_CXX_FLAGS_RELEASE "-O3")
set(CMAKE_CXX_FLAGS_RELWITHDEBINFO "-O3 -g")

find_package(Eigen3 3.4 CONFIG REQUIRED)
find_package(TBB 2021 CONFIG REQUIRED)
find_package(embree 3 CONFIG REQUIRED)
find_package(tomlplusplus CONFIG REQUIRED)
find_package(CLI11 CONFIG REQUIRED)
find_package(nlohmann_json 3 CONFIG REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
list(APPEND CMAKE_MODULE_PATH "/usr/lib/${CMAKE_LIBRARY_ARCHITECTURE}/cmake/OpenVDB")
find_package(OpenVDB 10 REQUIRED)
find_package(OpenEXR CONFIG REQUIRED)

option(HAIRREF_BUILD_TESTS "Build unit tests and benchmarks" ON)

# Sanitizer builds (scripts/test.sh --sanitize address|thread, docs/testing.md):
# HAIRREF_SANITIZE = "address,undefined" or "thread" instruments everything built here.
# HAIRREF_FUZZ (clang only) adds the libFuzzer targets of tests/fuzz/ (scripts/fuzz.sh).
set(HAIRREF_SANITIZE "" CACHE STRING "Sanitizers for every target (address,undefined or thread)")
option(HAIRREF_FUZZ "Build the libFuzzer targets (clang; with AddressSanitizer and UBSan)" OFF)
if(HAIRREF_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "HAIRREF_FUZZ needs clang (cmake -DCMAKE_CXX_COMPILER=clang++; scripts/fuzz.sh does this)")
  endif()
  set(HAIRREF_SANITIZE "address,undefined")
  set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} -fsanitize=fuzzer-no-link")
endif()
if(HAIRREF_SANITIZE)
  set(CMAKE_CXX_FLAGS "${CMAKE_CXX_FLAGS} -fsanitize=${HAIRREF_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g")
  set(CMAKE_EXE_LINKER_FLAGS "${CMAKE_EXE_LINKER_FLAGS} -fsanitize=${HAIRREF_SANITIZE}")
endif()

# Record compiler and flags for manifests (rule N7).
string(TOUPPER "${CMAKE_BUILD_TYPE}" _bt)
set(HAIRREF_COMPILE_FLAGS "${CMAKE_CXX_FLAGS} ${CMAKE_CXX_FLAGS_${_bt}}")
string(STRIP "${HAIRREF_COMPILE_FLAGS}" HAIRREF_COMPILE_FLAGS)
configure_file(src/core/build_info.h.in ${CMAKE_BINARY_DIR}/generated/hairref/build_info.h @ONLY)

file(GLOB HAIRREF_LIB_SOURCES CONFIGURE_DEPENDS
  src/core/*.cpp src/model/*.cpp src/io/*.cpp src/sim/*.cpp src/geom/*.cpp src/render/*.cpp src/pipeline/*.cpp src/oracle/*.cpp src/study/*.cpp src/cluster/*.cpp)
list(FILTER HAIRREF_LIB_SOURCES EXCLUDE REGEX "_(test|bench)\\.cpp$")

add_library(hairref_lib STATIC ${HAIRREF_LIB_SOURCES})
set_target_properties(hairref_lib PROPERTIES OUTPUT_NAME hairref POSITION_INDEPENDENT_CODE ON EXPORT_NAME hairref)
target_include_directories(hairref_lib
  PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/src> $<BUILD_INTERFACE:${CMAKE_BINARY_DIR}/generated>
         $<INSTALL_INTERFACE:include/hairref>
  PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(hairref_lib
  PUBLIC Eigen3::Eigen TBB::tbb
  PRIVATE embree OpenVDB::openvdb OpenEXR::OpenEXR tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)

# find_package(hairref) for a GPU project's own tests: the library, its headers and the
# tool, exported as hairref::hairref (docs/oracle.md has a worked example).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)
install(TARGETS hairref_lib EXPORT hairrefTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY src/ DESTINATION include/hairref FILES_MATCHING PATTERN "*.h")
install(FILES ${CMAKE_BINARY_DIR}/generated/hairref/build_info.h DESTINATION include/hairref/hairref)
install(EXPORT hairrefTargets NAMESPACE hairref:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hairref)
configure_package_config_file(cmake/hairrefConfig.cmake.in ${CMAKE_BINARY_DIR}/hairrefConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hairref)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/hairrefConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/hairrefConfig.cmake ${CMAKE_BINARY_DIR}/hairrefConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/hairref)

add_executable(hairref src/cli/main.cpp)
install(TARGETS hairref RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
target_link_libraries(hairref PRIVATE hairref_lib CLI11::CLI11 nlohmann_json::nlohmann_json)

# The Vulkan side (src/gpu, docs/gpu.md): the compute runner, the GPU build of the sdk11
# passes (hairref run --backend vulkan) and the check of the SDK's own simulation shader
# against the sdk11 passes. Built when the Vulkan loader and glslangValidator are there.
option(HAIRREF_REQUIRE_VULKAN "Fail the configure when the Vulkan side cannot be built (the test command sets it)" OFF)
find_package(Vulkan COMPONENTS glslangValidator)
if(HAIRREF_REQUIRE_VULKAN AND NOT (Vulkan_FOUND AND Vulkan_glslangValidator_FOUND))
  message(FATAL_ERROR "HAIRREF_REQUIRE_VULKAN: the Vulkan loader or glslangValidator is missing (bash scripts/setup.sh installs libvulkan-dev glslang-tools mesa-vulkan-drivers)")
endif()
if(Vulkan_FOUND AND Vulkan_glslangValidator_FOUND)
  set(HAIRREF_SHADER_DIR ${CMAKE_BINARY_DIR}/shaders)
  add_library(hairref_gpu STATIC src/gpu/vk_compute.cpp src/gpu/sdk11_vulkan.cpp)
  target_include_directories(hairref_gpu PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/src)
  target_link_libraries(hairref_gpu PUBLIC hairref_lib Vulkan::Vulkan)
  target_compile_definitions(hairref_gpu PRIVATE HAIRREF_SHADER_DIR="${HAIRREF_SHADER_DIR}")
  target_link_libraries(hairref PRIVATE hairref_gpu)
  target_compile_definitions(hairref PRIVATE HAIRREF_HAVE_VULKAN=1)
  add_executable(hairref_shader_check src/gpu/sdk11_shader_check.cpp)
  target_link_libraries(hairref_shader_check PRIVATE hairref_gpu CLI11::CLI11)
  # HLSL twins of the CPU passes, compiled to SPIR-V at build time.
  # The stage from the name: ...VS or VS... a vertex shader, ...PS, ...PSSmall, ...PSShadows
  # or PS... a pixel shader, else compute.
  function(hairref_shader_stage entry out)
    set(stage comp)
    if(entry MATCHES "(^VS|VS$)")
      set(stage vert)
    elseif(entry MATCHES "(^PS|PS(Small|Shadows)?$)")
      set(stage frag)
    endif()
    set(${out} ${stage} PARENT_SCOPE)
  endfunction()
  file(GLOB HAIRREF_HLSL CONFIGURE_DEPENDS src/gpu/shaders/*.hlsl)
  file(GLOB HAIRREF_HLSLI CONFIGURE_DEPENDS src/gpu/shaders/*.hlsli)  # shared code the twins include
  set(HAIRREF_SPV)
  foreach(hlsl ${HAIRREF_HLSL})
    get_filename_component(entry ${hlsl} NAME_WE)
    set(spv ${HAIRREF_SHADER_DIR}/${entry}.spv)
    hairref_shader_stage(${entry} stage)
    add_custom_command(OUTPUT ${spv}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${HAIRREF_SHADER_DIR}
      COMMAND Vulkan::glslangValidator -D -V -e ${entry} -S ${stage} --hlsl-iomap --auto-map-bindings
              --stb 10 --ssb 20 --suavb 30 --scb 40 ${hlsl} -o ${spv} --quiet
      DEPENDS ${hlsl} ${HAIRREF_HLSLI} COMMENT "HLSL -> SPIR-V: ${entry}")
    list(APPEND HAIRREF_SPV ${spv})
  endforeach()
  # The discrimination suite's injected shader bugs, ENTRY:BUG each, built as ENTRY.BUG.spv
  # with -DHAIRREF_BUG_BUG (gpu/sdk11_vulkan.cpp lists what each one does).
  set(HAIRREF_SHADER_BUGS
    UpdateParticlesSimulate:ODD_BEFORE_EVEN UpdateParticlesSimulate:COLLISION_SIGN UpdateParticlesSimulate:ROOT_FREE
    UpdateParticlesSimulate:TIME_STEP UpdateParticlesSimulate:REST_LENGTH TessellateGSBSplineSB:CATMULL_ROM
    TessellateVSBSplineSBCFs:NO_GRAM_SCHMIDT voxelizeObstacles:NO_SHRINK fluidJacobiSweep:JACOBI_NO_BOUNDARY
    fluidAdvectVelocity:ADVECT_FORWARD InterpolateDSSingleStrand:CLUMP_RADIUS_FLIP InterpolateDSMultiStrand:BARY_SWAP
    InterpolateDSMultiStrandCollisionsWithGS:COLLISION_THRESHOLD InterpolateGSDepthVS:SHADOW_STRIP_WIDTH
    RenderPS:PRIMARY_SHIFT_SIGN)
  foreach(pair ${HAIRREF_SHADER_BUGS})
    string(REPLACE ":" ";" parts ${pair})
    list(GET parts 0 entry)
    list(GET parts 1 bug)
    set(spv ${HAIRREF_SHADER_DIR}/${entry}.${bug}.spv)
    hairref_shader_stage(${entry} stage)
    add_custom_command(OUTPUT ${spv}
      COMMAND ${CMAKE_COMMAND} -E make_directory ${HAIRREF_SHADER_DIR}
      COMMAND Vulkan::glslangValidator -D -V -e ${entry} -S ${stage} --hlsl-iomap --auto-map-bindings
              --stb 10 --ssb 20 --suavb 30 --scb 40 -DHAIRREF_BUG_${bug} ${CMAKE_CURRENT_SOURCE_DIR}/src/gpu/shaders/${entry}.hlsl
              -o ${spv} --quiet
      DEPENDS src/gpu/shaders/${entry}.hlsl ${HAIRREF_HLSLI} COMMENT "HLSL -> SPIR-V: ${entry} with bug ${bug}")
    list(APPEND HAIRREF_SPV ${spv})
  endforeach()
  add_custom_target(hairref_shaders ALL DEPENDS ${HAIRREF_SPV})
  add_dependencies(hairref hairref_shaders)
else()
  message(STATUS "Vulkan not found: hairref_shader_check is not built (scripts/setup.sh installs libvulkan-dev)")
endif()

if(HAIRREF_BUILD_TESTS)
  enable_testing()
  find_package(GTest CONFIG REQUIRED)
  include(GoogleTest)
  file(GLOB HAIRREF_UNIT_TESTS CONFIGURE_DEPENDS src/*/*_test.cpp)
  if(NOT TARGET hairref_gpu)
    list(FILTER HAIRREF_UNIT_TESTS EXCLUDE REGEX "src/gpu/")
  endif()
  file(GLOB HAIRREF_SUITE_TESTS CONFIGURE_DEPENDS tests/*_test.cpp)
  add_executable(hairref_tests ${HAIRREF_UNIT_TESTS} ${HAIRREF_SUITE_TESTS} tests/test_util.cpp)
  target_include_directories(hairref_tests PRIVATE tests ${STB_INCLUDE_DIR})
  target_link_libraries(hairref_tests PRIVATE hairref_lib embree GTest::gtest GTest::gtest_main
    tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json OpenEXR::OpenEXR)
  target_compile_definitions(hairref_tests PRIVATE
    HAIRREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}"
    HAIRREF_BINARY_PATH="$<TARGET_FILE:hairref>")
  add_dependencies(hairref_tests hairref)
  if(TARGET hairref_gpu)
    target_link_libraries(hairref_tests PRIVATE hairref_gpu)
    target_compile_definitions(hairref_tests PRIVATE HAIRREF_SHADER_DIR="${HAIRREF_SHADER_DIR}")
    add_dependencies(hairref_tests hairref_shaders)
  endif()
  # Labels: suite names ending in "Stability" get the 'stability' label, "Slow" get 'slow',
  # everything else is 'fast'. CI runs fast + stability.
  gtest_discover_tests(hairref_tests
    TEST_FILTER "-*Stability*:*Slow*" PROPERTIES LABELS fast DISCOVERY_TIMEOUT 60)
  gtest_discover_tests(hairref_tests
    TEST_FILTER "*Stability*" PROPERTIES LABELS stability DISCOVERY_TIMEOUT 60)
  gtest_discover_tests(hairref_tests
    TEST_FILTER "*Slow*" PROPERTIES LABELS slow DISCOVERY_TIMEOUT 60)
  # A one-node Slurm cluster started by the test: a 24-frame sequence as 4 array tasks
  # against the same sequence run locally (docs/cluster.md). Skipped without slurm-wlm/munge.
  add_test(NAME Cluster.SlurmSequenceEqualsTheLocalOne
           COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/tests/cluster/slurm_sequence.sh $<TARGET_FILE:hairref>)
  set_tests_properties(Cluster.SlurmSequenceEqualsTheLocalOne PROPERTIES LABELS cluster SKIP_RETURN_CODE 77 TIMEOUT 600)

  find_package(benchmark CONFIG)
  if(benchmark_FOUND)
    file(GLOB HAIRREF_BENCH CONFIGURE_DEPENDS src/*/*_bench.cpp tests/bench/*_bench.cpp)
    if(NOT TARGET hairref_gpu)
      list(FILTER HAIRREF_BENCH EXCLUDE REGEX "src/gpu/")
    endif()
    if(HAIRREF_BENCH)
      add_executable(hairref_bench ${HAIRREF_BENCH})
      target_link_libraries(hairref_bench PRIVATE hairref_lib benchmark::benchmark benchmark::benchmark_main)
      if(TARGET hairref_gpu)
        target_link_libraries(hairref_bench PRIVATE hairref_gpu)
        add_dependencies(hairref_bench hairref_shaders)
      endif()
      target_compile_definitions(hairref_bench PRIVATE HAIRREF_SOURCE_DIR="${CMAKE_CURRENT_SOURCE_DIR}")
    endif()
  endif()
endif()

if(HAIRREF_FUZZ)
  # One executable per loader from one source (tests/fuzz/fuzz_loaders.cpp).
  foreach(target sdk11_hair sdk11_collisions recorded_transforms triangulation dds raw8 sdkmesh cyhair tfx obj scene_toml
                 npy layout_json png exr)
    add_executable(fuzz_${target} tests/fuzz/fuzz_loaders.cpp)
    target_compile_definitions(fuzz_${target} PRIVATE HAIRREF_FUZZ_TARGET="${target}")
    target_link_libraries(fuzz_${target} PRIVATE hairref_lib)
    target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  endforeach()
endif()
