# Embeds server/api/openapi.json into the binary as a raw string literal (agv::openapi_document()).
# Run with `cmake -DIN=... -DOUT=... -P embed_openapi.cmake` by the custom command in
# server/CMakeLists.txt, so that editing the JSON rebuilds only the generated file.
file(READ "${IN}" _doc)
string(FIND "${_doc}" ")agv_openapi\"" _clash)
if(NOT _clash EQUAL -1)
  message(FATAL_ERROR "openapi.json contains the raw-string delimiter )agv_openapi\"")
endif()
set(_out "// Generated from server/api/openapi.json by server/api/embed_openapi.cmake. Do not edit.\n")
string(APPEND _out "#include \"server/api/api.hpp\"\n\nnamespace agv {\n")
string(APPEND _out "std::string_view openapi_document() {\n  static constexpr char kDoc[] = R\"agv_openapi(${_doc})agv_openapi\";\n")
string(APPEND _out "  return {kDoc, sizeof kDoc - 1};\n}\n}  // namespace agv\n")
file(WRITE "${OUT}.tmp" "${_out}")
file(COPY_FILE "${OUT}.tmp" "${OUT}" ONLY_IF_DIFFERENT)
file(REMOVE "${OUT}.tmp")
