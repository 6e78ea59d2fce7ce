# Run before pixent_tracer's archive is made: fails the build if the AVX2 build of the
# path tracer (paths_avx2.cpp) could run on a CPU without AVX2 outside the calls that
# integrator.cpp makes only where the CPU has it. That is, if its object has AVX code in
# a global or weak function outside an avx2 namespace (an inline function or template
# that another object's baseline copy could be replaced by at link time: the baseline
# copies of inline functions it also emits, from the headers included before its target
# pragma, are harmless), or if its static initialisers, which run on every CPU, hold AVX
# code or call the avx2 namespaces' functions. Its variables: NM, OBJDUMP and OBJECT.
foreach(tool NM OBJDUMP)
    if(NOT ${tool})
        message(FATAL_ERROR "no ${tool} (CMAKE_${tool}) to check ${OBJECT} with")
    endif()
endforeach()

# The functions that hold AVX instructions (a ymm register, or a VEX-encoded
# instruction on xmm registers), by their mangled names
execute_process(COMMAND ${OBJDUMP} -d --no-show-raw-insn ${OBJECT}
    COMMAND awk "/^[0-9a-f]+ <.*>:$/ { name = $2 }
                 /%ymm|\tv[a-z0-9]+[ \t].*%xmm/ { if (!(name in seen)) { seen[name] = 1; print name } }"
    OUTPUT_VARIABLE avx_functions RESULT_VARIABLE objdump_result)
if(NOT objdump_result EQUAL 0)
    message(FATAL_ERROR "${OBJDUMP} ${OBJECT} failed")
endif()
string(REGEX REPLACE "[<>:]" "" avx_functions "${avx_functions}")
string(REPLACE "\n" ";" avx_functions "${avx_functions}")

# The object's global and weak definitions
execute_process(COMMAND ${NM} --defined-only ${OBJECT}
    OUTPUT_VARIABLE symbols ERROR_VARIABLE nm_error RESULT_VARIABLE nm_result)
if(NOT nm_result EQUAL 0)
    message(FATAL_ERROR "${NM} ${OBJECT} failed: ${nm_error}")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
set(exported "")
set(initialisers "")
foreach(line IN LISTS lines)
    if(NOT line MATCHES "^[0-9a-f]+ ([A-Za-z]) ([^ ]+)$")
        continue()
    endif()
    # (each MATCHES below sets CMAKE_MATCH_n anew)
    set(type ${CMAKE_MATCH_1})
    set(name ${CMAKE_MATCH_2})
    if(type MATCHES "[A-Z]")
        list(APPEND exported ${name})
    endif()
    if(name MATCHES "^(_GLOBAL__sub_I|__cxx_global_var_init)")
        list(APPEND initialisers ${name})
    endif()
endforeach()

foreach(name IN LISTS avx_functions)
    if(name STREQUAL "")
        continue()
    endif()
    list(FIND initialisers ${name} initialiser)
    if(NOT initialiser EQUAL -1)
        message(FATAL_ERROR "${OBJECT}: the static initialiser ${name} holds AVX code")
    endif()
    list(FIND exported ${name} global)
    # pixent::avx2::, pixent::wide::avx2:: and pixent::paths::avx2::, mangled
    if(NOT global EQUAL -1 AND NOT name MATCHES "^_ZNK?6pixent(4wide|5paths)?4avx2")
        message(FATAL_ERROR "${OBJECT} defines ${name} with AVX code outside an avx2 "
            "namespace: an inline function or template a baseline object's copy of may "
            "be replaced by this AVX2 one (see tracer/kernel/paths_avx2.cpp)")
    endif()
endforeach()

# What the initialisers call, by their relocations
foreach(name IN LISTS initialisers)
    execute_process(COMMAND ${OBJDUMP} -d -r --no-show-raw-insn ${OBJECT}
        COMMAND awk "/^[0-9a-f]+ <.*>:$/ { inside = ($2 == \"<${name}>:\") }
                     inside && /R_X86_64/ { print $3 }"
        OUTPUT_VARIABLE called RESULT_VARIABLE objdump_result)
    if(NOT objdump_result EQUAL 0)
        message(FATAL_ERROR "${OBJDUMP} ${OBJECT} failed")
    endif()
    if(called MATCHES "_ZNK?6pixent(4wide|5paths)?4avx2[^\n]*")
        message(FATAL_ERROR "${OBJECT}: the static initialiser ${name} calls AVX2 code "
            "(${CMAKE_MATCH_0})")
    endif()
endforeach()
