# cmake -DDIR=<dir> -DPATTERNS=<glob,...> -DOUTPUT=<file.cpp> -DHEADER=<header>
#       -DNAMESPACE=<ns> -DTYPE=<struct> -DFUNCTION=<name> -P embed_files.cmake
# Writes every file under DIR matching PATTERNS into OUTPUT as raw string literals: a table of
# TYPE {name, text} entries keyed by the path relative to DIR, returned by FUNCTION() as a
# std::span (declared in HEADER). Used for shaders/ and web/, which are text.
cmake_minimum_required(VERSION 3.25)

string(REPLACE "," ";" patterns "${PATTERNS}")
set(globs "")
foreach(pattern IN LISTS patterns)
    list(APPEND globs ${DIR}/${pattern})
endforeach()
file(GLOB_RECURSE files RELATIVE ${DIR} ${globs})
list(SORT files)
if(NOT files)
    message(FATAL_ERROR "${DIR}: no files matching ${PATTERNS} to embed")
endif()

set(delimiter "vvr_embed")
set(out "// Generated from ${DIR} by cmake/embed_files.cmake; do not edit.\n\n")
string(APPEND out "#include \"${HEADER}\"\n\n")
string(APPEND out "namespace ${NAMESPACE} {\nnamespace {\n\n")
string(APPEND out "constexpr ${TYPE} kFiles[] = {\n")
foreach(name IN LISTS files)
    file(READ ${DIR}/${name} text)
    string(FIND "${text}" ")${delimiter}\"" clash)
    if(NOT clash EQUAL -1)
        message(FATAL_ERROR "${DIR}/${name} contains the raw string delimiter )${delimiter}\"")
    endif()
    string(APPEND out "    {\"${name}\", R\"${delimiter}(${text})${delimiter}\"},\n")
endforeach()
string(APPEND out "};\n\n}  // namespace\n\n")
string(APPEND out "std::span<const ${TYPE}> ${FUNCTION}() { return kFiles; }\n\n")
string(APPEND out "}  // namespace ${NAMESPACE}\n")

file(WRITE ${OUTPUT} "${out}")
