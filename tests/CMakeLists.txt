# tdm_test(<name> SOURCES <files> LIBS <targets> [LABELS <labels>] [TIMEOUT <s>] [PROCESSORS <n>])
# One executable per test file; gtest_discover_tests registers each TEST with its labels.
# PROCESSORS: the cores a test keeps busy, so ctest -j does not run others beside it.
function(tdm_test name)
  cmake_parse_arguments(ARG "" "TIMEOUT;PROCESSORS" "SOURCES;LIBS;LABELS" ${ARGN})
  if(NOT ARG_PROCESSORS)
    set(ARG_PROCESSORS 1)
  endif()
  if(NOT ARG_LABELS)
    set(ARG_LABELS unit)
  endif()
  if(NOT ARG_TIMEOUT)
    set(ARG_TIMEOUT 120)
  endif()
  add_executable(${name} ${ARG_SOURCES})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main tdm_warnings)
  gtest_discover_tests(${name}
    PROPERTIES LABELS "${ARG_LABELS}" TIMEOUT ${ARG_TIMEOUT} PROCESSORS ${ARG_PROCESSORS}
               ENVIRONMENT "LCM_DEFAULT_URL=memq://"
    DISCOVERY_TIMEOUT 60)
endfunction()

add_subdirectory(common)
add_subdirectory(lcmtypes)
add_subdirectory(learner)
add_subdirectory(actor)
add_subdirectory(planner)
add_subdirectory(apps)
add_subdirectory(integration)

add_test(NAME layering.algorithm_code_has_no_transport
  COMMAND sh -c "! grep -rnE '#include [<\"]([^>\"]*lcmt_|lcm/|mujoco/|google/protobuf/)' common learner actor planner --include=*.h --include=*.cc --exclude-dir=node --exclude-dir=run --exclude-dir=mujoco --exclude-dir=hardware --exclude-dir=proto"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(layering.algorithm_code_has_no_transport PROPERTIES LABELS unit)

# the floors: nothing below apps/ includes apps/; the actor includes neither learner nor planner,
# the planner (node included) no learner, and the learner's algorithm code neither actor nor
# planner; only learner/run (it evaluates with an env and a planner), learner/node above it and apps/ reach across
add_test(NAME layering.no_import_runs_back_up
  COMMAND sh -c "! grep -rnE '#include \"apps/' common lcmtypes learner actor planner && ! grep -rnE '#include \"(learner|planner)/' actor && ! grep -rnE '#include \"learner/' planner && ! grep -rnE '#include \"(actor|planner)/' learner --include=*.h --include=*.cc --exclude-dir=node --exclude-dir=run"
  WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
set_tests_properties(layering.no_import_runs_back_up PROPERTIES LABELS unit)

# the project documents itself: every document and section the tree cites is in docs/
add_test(NAME docs.citations_resolve COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_citations_test.sh ${PROJECT_SOURCE_DIR})
set_tests_properties(docs.citations_resolve PROPERTIES LABELS unit FAIL_REGULAR_EXPRESSION "FAIL \\(")

# the house format (.clang-format) holds for every C++ file in the tree
find_program(TDM_CLANG_FORMAT NAMES clang-format clang-format-14)
if(TDM_CLANG_FORMAT)
  add_test(NAME format.clang_format_clean
    COMMAND sh -c "find common lcmtypes learner actor planner apps python tests bench \\( -name '*.h' -o -name '*.cc' \\) -print0 | xargs -0 ${TDM_CLANG_FORMAT} --style=file --dry-run -Werror"
    WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})
  set_tests_properties(format.clang_format_clean PROPERTIES LABELS unit)
else()
  add_test(NAME format.clang_format_clean COMMAND sh -c "echo 'SKIP (format): clang-format not installed (deploy/setup.sh installs it)'")
  set_tests_properties(format.clang_format_clean PROPERTIES LABELS unit SKIP_REGULAR_EXPRESSION "SKIP \\(format\\)")
endif()
