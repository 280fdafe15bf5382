# Fuzz targets (issue 13; docs/fuzzing.md). Two ways to build them:
# * always (GCC or Clang): `<target>_replay`, the target with a main that runs it on files, so
#   that ctest replays the seed corpus and the crashes found (fuzz/corpus, fuzz/crashes);
# * with Clang and -DMOTIONRECON_BUILD_FUZZERS=ON (scripts/fuzz.sh does it in build/fuzz):
#   the libFuzzer binaries, the core built with AddressSanitizer and UBSan.
foreach(target fuzz_bvh fuzz_solvers)
  if(MOTIONRECON_BUILD_FUZZERS)
    add_executable(${target} ${target}.cc)
    target_link_libraries(${target} PRIVATE motionrecon::core)
    target_compile_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${target} PRIVATE -fsanitize=fuzzer,address,undefined)
  elseif(MOTIONRECON_BUILD_TESTS)
    add_executable(${target}_replay ${target}.cc replay_main.cc)
    target_link_libraries(${target}_replay PRIVATE motionrecon::core)
    add_test(NAME ${target}_replay
      COMMAND ${target}_replay ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${target} ${CMAKE_CURRENT_SOURCE_DIR}/crashes/${target})
  endif()
endforeach()
