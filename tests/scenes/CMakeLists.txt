# The scenes of our own (data/README.md): the committed files are what
# data/tools/make_scenes.py writes, and they pass its checks.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
    add_test(NAME data.MakeScenesCheck
             COMMAND ${Python3_EXECUTABLE} ${PROJECT_SOURCE_DIR}/data/tools/make_scenes.py
                     --check --quiet)
endif()
