# Fails when a source of server/PART includes a header of a server part that is not in ALLOWED
# (its DEPENDS in server/CMakeLists.txt) or of the part itself. Run by the build for each part:
#   cmake -DPART=name "-DALLOWED=a;b" -DDIR=server/name -DSTAMP=file -P check_layers.cmake
cmake_minimum_required(VERSION 3.25)
file(GLOB_RECURSE _files "${DIR}/*.cpp" "${DIR}/*.hpp")
set(_bad "")
foreach(_f IN LISTS _files)
  file(STRINGS "${_f}" _lines REGEX "^[ \t]*#[ \t]*include[ \t]+\"server/")
  foreach(_line IN LISTS _lines)
    if(_line MATCHES "\"server/([A-Za-z0-9_]+)/")
      set(_used "${CMAKE_MATCH_1}")
      if(NOT _used STREQUAL PART AND NOT _used IN_LIST ALLOWED)
        string(APPEND _bad "\n  ${_f}: ${_line}")
      endif()
    elseif(_line MATCHES "\"server/[^/\"]+\"")
      string(APPEND _bad "\n  ${_f}: ${_line} (headers live in a part: server/<part>/...)")
    endif()
  endforeach()
endforeach()
if(_bad)
  message(FATAL_ERROR "server/${PART} may use only [${ALLOWED}]; these includes go against the "
                      "direction of dependencies (see docs/architecture.md):${_bad}")
endif()
file(WRITE "${STAMP}" "ok\n")
