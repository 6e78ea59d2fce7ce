# Fails when a source file includes a header of a layer above its own
# (docs/architecture.md, "Layers"):
#   sampler/core       pixent's foundations: nothing of pixent's outside core
#   sampler/format     the file formats: core and format only
#   sampler/, images   the processor: not the tracer
#   tracer/            the processor's public headers only, never its private ones
#   tracer/workflow    included only by the programs and the farm (and the tests, not
#                      checked here)
#   tracer/farm        included only by the programs
#   oiioplugin/        the processor, not the tracer
#   */cmd/             the programs: included by nothing
# Run as cmake -DROOT=<tree> -P check_layers.cmake.
if(NOT ROOT)
    message(FATAL_ERROR "check_layers.cmake: set ROOT to the tree to check")
endif()

# What the tracer, the plugin and the workflow may include of the processor.
set(processor_public
    sampler/allocation.h
    sampler/criterion.h
    sampler/maps.h
    sampler/maps_spool.h
    sampler/measures.h
    sampler/record.h
    sampler/sample.h
    sampler/images/heat_maps.h
    sampler/images/images_loader.h
    sampler/images/images_module.h)

# Which of pixent's headers `file` may include, as a list of allowed prefixes and files.
function(allowed_for file out)
    if(file MATCHES "^sampler/core/")
        set(ok sampler/core/)
    elseif(file MATCHES "^sampler/format/")
        set(ok sampler/core/ sampler/format/)
    elseif(file MATCHES "^sampler/")
        set(ok sampler/)
    elseif(file MATCHES "^tracer/(workflow|farm|cmd)/")
        set(ok sampler/core/ sampler/format/ ${processor_public} tracer/)
    elseif(file MATCHES "^tracer/")
        set(ok sampler/core/ sampler/format/ ${processor_public} tracer/)
        set(not_ok tracer/workflow/ tracer/farm/)
    elseif(file MATCHES "^oiioplugin/")
        set(ok sampler/core/ sampler/format/ ${processor_public} oiioplugin/)
    endif()
    set(${out} "${ok}" PARENT_SCOPE)
    set(${out}_not "${not_ok}" PARENT_SCOPE)
endfunction()

function(starts_with_any text prefixes out)
    set(${out} FALSE PARENT_SCOPE)
    foreach(p IN LISTS prefixes)
        string(FIND "${text}" "${p}" at)
        if(at EQUAL 0)
            set(${out} TRUE PARENT_SCOPE)
            return()
        endif()
    endforeach()
endfunction()

file(GLOB_RECURSE sources RELATIVE ${ROOT}
     ${ROOT}/sampler/*.h ${ROOT}/sampler/*.cpp
     ${ROOT}/tracer/*.h ${ROOT}/tracer/*.cpp
     ${ROOT}/oiioplugin/*.h ${ROOT}/oiioplugin/*.cpp)
set(violations "")
foreach(file IN LISTS sources)
    allowed_for(${file} ok)
    file(STRINGS ${ROOT}/${file} lines REGEX "^[ \t]*#[ \t]*include[ \t]+\"")
    foreach(line IN LISTS lines)
        string(REGEX REPLACE "^[ \t]*#[ \t]*include[ \t]+\"([^\"]+)\".*" "\\1" header
                             "${line}")
        # Only pixent's own headers are layered
        if(NOT header MATCHES "^(sampler|tracer|oiioplugin)/")
            continue()
        endif()
        starts_with_any(${header} "${ok}" allowed)
        starts_with_any(${header} "${ok_not}" refused)
        if(header MATCHES "/cmd/" AND NOT file MATCHES "/cmd/")
            set(refused TRUE)
        endif()
        if(NOT allowed OR refused)
            string(APPEND violations "\n  ${file}: includes \"${header}\"")
        endif()
    endforeach()
endforeach()
if(violations)
    message(FATAL_ERROR "includes that climb a layer (docs/architecture.md):${violations}")
endif()
