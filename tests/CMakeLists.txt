include(GoogleTest)

# Each test folder mirrors a source folder; a folder joins once it exists.
foreach(_dir support sampler tracer workflow farm cli plugin bench fuzz hardening scenes)
    if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${_dir}/CMakeLists.txt)
        add_subdirectory(${_dir})
    endif()
endforeach()
