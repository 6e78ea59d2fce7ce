# Run before pixent_tracer's archive is made: fails the build if the AVX2 build of the
# path tracer (paths_avx2.cpp) could run on a CPU without AVX2 outside the calls that
# integrator.cpp makes only where the CPU has it. That is, if its object defines a
# global or weak symbol outside an avx2 namespace (an inline function another object's
# baseline copy could be replaced by at link time), or if its static initialisers, which
# run on every CPU, hold AVX code or call the avx2 namespaces' functions. Its variables: NM, OBJDUMP and OBJECT.
foreach(tool NM OBJDUMP)
    if(NOT ${tool})
        message(FATAL_ERROR "no ${tool} (CMAKE_${tool}) to check ${OBJECT} with")
    endif()
endforeach()
execute_process(COMMAND ${NM} --defined-only --demangle ${OBJECT}
    OUTPUT_VARIABLE symbols ERROR_VARIABLE nm_error RESULT_VARIABLE nm_result)
if(NOT nm_result EQUAL 0)
    message(FATAL_ERROR "${NM} ${OBJECT} failed: ${nm_error}")
endif()
string(REPLACE "\n" ";" lines "${symbols}")
# llvm-objdump names a symbol to disassemble with another option
execute_process(COMMAND ${OBJDUMP} --version OUTPUT_VARIABLE objdump_version)
if(objdump_version MATCHES "LLVM")
    set(disassemble --disassemble-symbols=)
else()
    set(disassemble --disassemble=)
endif()
set(initialisers "")
foreach(line IN LISTS lines)
    # "address type name"; an upper-case type is a global or weak definition
    if(NOT line MATCHES "^[0-9a-f]+ ([A-Za-z]) (.*)$")
        continue()
    endif()
    set(type ${CMAKE_MATCH_1})
    set(name "${CMAKE_MATCH_2}")
    if(name MATCHES "^_GLOBAL__sub_I")
        list(APPEND initialisers ${name})
    elseif(type MATCHES "[A-Z]" AND NOT name MATCHES "::avx2::")
        message(FATAL_ERROR "${OBJECT} defines ${name} outside an avx2 namespace: an "
            "inline function or template a baseline object's copy of may be replaced by "
            "this AVX2 one (see tracer/paths_avx2.cpp)")
    endif()
endforeach()
foreach(name IN LISTS initialisers)
    # With its relocations: what it calls and reads is named
    execute_process(COMMAND ${OBJDUMP} -d -r -C --no-show-raw-insn ${disassemble}${name}
        ${OBJECT} OUTPUT_VARIABLE code RESULT_VARIABLE objdump_result)
    if(NOT objdump_result EQUAL 0)
        message(FATAL_ERROR "${OBJDUMP} ${OBJECT} failed")
    endif()
    if(code MATCHES "%ymm|[ \t]v[a-z0-9]+[ \t][^\n]*%xmm|::avx2::")
        message(FATAL_ERROR "${OBJECT}: the static initialiser ${name} holds or calls "
            "AVX2 code")
    endif()
endforeach()
