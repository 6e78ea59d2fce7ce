# Run by the custom command that makes pixent's copy of Draco's archive: fails the
# build if the copy, with its glTF members deleted, still defines tinygltf's or stb's
# symbols (as a Draco whose glTF members had other names would), and otherwise moves
# it to its final name. Its variables: NM, ARCHIVE (the copy) and OUTPUT.
if(NOT NM)
    message(FATAL_ERROR "no nm (CMAKE_NM) to check Draco's archive with")
endif()
execute_process(COMMAND ${NM} --defined-only ${ARCHIVE}
    OUTPUT_VARIABLE symbols ERROR_VARIABLE nm_error RESULT_VARIABLE nm_result)
if(NOT nm_result EQUAL 0)
    message(FATAL_ERROR "${NM} ${ARCHIVE} failed: ${nm_error}")
endif()
string(REGEX MATCH "[^\n ]*(tinygltf|stbi_)[^\n ]*" found "${symbols}")
if(found)
    file(REMOVE ${ARCHIVE})
    message(FATAL_ERROR "Draco's archive still defines tinygltf or stb after its glTF "
        "members were deleted (${found}); tracer/CMakeLists.txt lists those members")
endif()
file(RENAME ${ARCHIVE} ${OUTPUT})
