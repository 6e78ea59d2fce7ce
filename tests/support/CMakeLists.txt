# What the tests share: deep ray-sample files written by the tests themselves
# (docs/file-formats.md section 2), running a program, a scratch folder per test, and
# flat images compared but for their dates.
add_library(pixent_test_support STATIC deep_fixture.cpp flat_contents.cpp run.cpp
                                       scratch.cpp)
target_include_directories(pixent_test_support PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(pixent_test_support PUBLIC pixent_images OpenEXR::OpenEXR Imath::Imath
                                                 GTest::gtest)
target_compile_definitions(pixent_test_support PRIVATE
    PIXENT_TEST_SCRATCH_ROOT="${PROJECT_BINARY_DIR}/tests/scratch")
