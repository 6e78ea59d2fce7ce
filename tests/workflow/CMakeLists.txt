add_executable(two_pass_test two_pass_test.cpp)
target_link_libraries(two_pass_test PRIVATE pixent_test_support pixent_tracer GTest::gtest_main)
target_compile_definitions(two_pass_test PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_RENDER="$<TARGET_FILE:pixent-render>"
    PIXENT_TRACE="$<TARGET_FILE:pixent-trace>")
add_dependencies(two_pass_test pixent-render pixent-trace)
gtest_discover_tests(two_pass_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

add_executable(adaptive_test adaptive_test.cpp)
target_link_libraries(adaptive_test PRIVATE pixent_test_support pixent_workflow
                                            GTest::gtest_main)
gtest_discover_tests(adaptive_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# Every kind of output, decoded, against the list made before the layout moved:
# pixels, deep samples and header attributes unchanged.
find_program(PIXENT_IINFO iinfo REQUIRED)
find_program(PIXENT_OIIOTOOL oiiotool REQUIRED)
add_test(NAME workflow.ReferenceOutputs
         COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/reference_outputs.sh
                 ${CMAKE_RUNTIME_OUTPUT_DIRECTORY} ${PIXENT_BUILD_PLUGIN_DIR}
                 ${CMAKE_CURRENT_SOURCE_DIR}/reference_outputs.txt)

# The option set pixent-trace and pixent-render share, run as a user runs them
add_executable(trace_options_test trace_options_test.cpp)
target_link_libraries(trace_options_test PRIVATE pixent_test_support OpenEXR::OpenEXR
                                                 OpenImageIO::OpenImageIO
                                                 GTest::gtest_main)
target_compile_definitions(trace_options_test PRIVATE
    PIXENT_SOURCE_DATA_DIR="${PROJECT_SOURCE_DIR}/data"
    PIXENT_TRACE="$<TARGET_FILE:pixent-trace>"
    PIXENT_SAMPLE="$<TARGET_FILE:pixent-sample>"
    PIXENT_RENDER="$<TARGET_FILE:pixent-render>")
add_dependencies(trace_options_test pixent-trace pixent-sample pixent-render)
gtest_discover_tests(trace_options_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# Progress bars and the lists of files written, run as a user runs the programs
add_executable(progress_test progress_test.cpp)
target_link_libraries(progress_test PRIVATE pixent_test_support GTest::gtest_main)
target_compile_definitions(progress_test PRIVATE
    PIXENT_TRACE="$<TARGET_FILE:pixent-trace>"
    PIXENT_SAMPLE="$<TARGET_FILE:pixent-sample>"
    PIXENT_RENDER="$<TARGET_FILE:pixent-render>")
add_dependencies(progress_test pixent-trace pixent-sample pixent-render)
gtest_discover_tests(progress_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR})

# The commands and outputs the README and docs/plugin.md show, and pixent-trace --help's
# example, run with the build's programs and plugin
add_executable(docs_test docs_test.cpp)
target_link_libraries(docs_test PRIVATE pixent_test_support GTest::gtest_main)
target_compile_definitions(docs_test PRIVATE
    PIXENT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    PIXENT_BIN_DIR="${CMAKE_RUNTIME_OUTPUT_DIRECTORY}"
    PIXENT_PLUGIN_DIR="${PIXENT_BUILD_PLUGIN_DIR}")
add_dependencies(docs_test pixent-trace pixent-sample pixent-render pixent_imageio)
gtest_discover_tests(docs_test WORKING_DIRECTORY ${PROJECT_SOURCE_DIR}
                     PROPERTIES TIMEOUT 300)

# The passes of a time-limited run, planned on a fake clock
add_executable(time_limit_test time_limit_test.cpp)
target_link_libraries(time_limit_test PRIVATE pixent_workflow GTest::gtest_main)
gtest_discover_tests(time_limit_test)
