# Fails when a source file includes a header of a folder above its own: a folder
# includes only itself and the folders below it (docs/architecture.md, "Layers", has
# the table). Every include form counts: quoted and angled, rooted at the repository or
# relative to the including file's folder ("../maps.h"), from .h, .hpp, .cpp, .cc and
# .inc files.
# Run as cmake -DROOT=<tree> -P check_layers.cmake.
cmake_minimum_required(VERSION 3.20)
if(NOT ROOT)
    message(FATAL_ERROR "check_layers.cmake: set ROOT to the tree to check")
endif()

# The layer of a folder, by its path in the repository ("" when it is not pixent's).
function(layer_of dir out)
    set(layer "")
    foreach(known sampler/core sampler/format sampler/images sampler/run sampler/cmd
                  tracer/gltf tracer/kernel tracer/workflow tracer/farm tracer/cmd)
        if(dir STREQUAL known OR dir MATCHES "^${known}/")
            set(layer ${known})
            break()
        endif()
    endforeach()
    if(NOT layer)
        if(dir MATCHES "^(sampler|tracer|oiioplugin)(/|$)")
            set(layer ${CMAKE_MATCH_1})
        endif()
    endif()
    set(${out} "${layer}" PARENT_SCOPE)
endfunction()

# What each layer may include: itself and the layers below it. sampler/core and
# sampler/format are the foundations everyone may include.
set(foundations sampler/core sampler/format)
set(below_sampler/core sampler/core)
set(below_sampler/format ${foundations})
set(below_sampler ${foundations} sampler)
set(below_sampler/images ${foundations} sampler sampler/images)
set(below_sampler/run ${foundations} sampler sampler/images sampler/run)
set(below_sampler/cmd ${foundations} sampler sampler/images sampler/run sampler/cmd)
set(below_tracer ${foundations} sampler sampler/images tracer tracer/gltf tracer/kernel)
set(below_tracer/gltf ${foundations} sampler sampler/images tracer tracer/gltf)
set(below_tracer/kernel ${foundations} sampler sampler/images tracer tracer/kernel)
set(below_tracer/workflow ${below_tracer} tracer/workflow)
set(below_tracer/farm ${below_tracer/workflow} tracer/farm)
set(below_tracer/cmd ${below_tracer/farm} tracer/cmd)
set(below_oiioplugin ${foundations} sampler sampler/images oiioplugin)

# Above the processor, its public headers alone: the tracer's layers and the plugin
# never include its private ones.
set(processor_public
    sampler/allocation.h
    sampler/criterion.h
    sampler/maps.h
    sampler/maps_spool.h
    sampler/measures.h
    sampler/record.h
    sampler/images/heat_maps.h
    sampler/images/images_loader.h
    sampler/images/images_module.h)
set(public_only tracer tracer/gltf tracer/kernel tracer/workflow tracer/farm tracer/cmd
                oiioplugin)

# The repository path that `header`, included from a file in `dir`, names.
function(resolve dir form header out)
    set(path ${header})
    if(form STREQUAL "\"" AND (header MATCHES "^\\.\\.?/" OR EXISTS ${ROOT}/${dir}/${header}))
        set(path ${dir}/${header})
    endif()
    cmake_path(NORMAL_PATH path)
    set(${out} ${path} PARENT_SCOPE)
endfunction()

set(sources "")
foreach(top sampler tracer oiioplugin)
    foreach(ext h hpp cpp cc inc)
        file(GLOB_RECURSE found RELATIVE ${ROOT} ${ROOT}/${top}/*.${ext})
        list(APPEND sources ${found})
    endforeach()
endforeach()
list(SORT sources)

set(include_line "^[ \t]*#[ \t]*include[ \t]*([\"<])([^\">]+)[\">]")
set(violations "")
foreach(file IN LISTS sources)
    get_filename_component(dir ${file} DIRECTORY)
    layer_of("${dir}" layer)
    file(STRINGS ${ROOT}/${file} lines REGEX "${include_line}")
    foreach(line IN LISTS lines)
        string(REGEX MATCH "${include_line}" _ "${line}")
        resolve("${dir}" "${CMAKE_MATCH_1}" "${CMAKE_MATCH_2}" header)
        get_filename_component(header_dir ${header} DIRECTORY)
        layer_of("${header_dir}" header_layer)
        # Only pixent's own headers are layered
        if(NOT header_layer OR NOT header MATCHES "^(sampler|tracer|oiioplugin)/")
            continue()
        endif()
        list(FIND below_${layer} ${header_layer} at)
        set(why "")
        if(at EQUAL -1)
            set(why "${header_layer}/ is not below ${layer}/")
        elseif(layer IN_LIST public_only AND header_layer MATCHES "^sampler(/images)?$"
               AND NOT header IN_LIST processor_public)
            set(why "a private header of the processor")
        endif()
        if(why)
            string(APPEND violations "\n  ${file}: includes \"${header}\" (${why})")
        endif()
    endforeach()
endforeach()
if(violations)
    message(FATAL_ERROR "includes that climb a layer (docs/architecture.md):${violations}")
endif()
