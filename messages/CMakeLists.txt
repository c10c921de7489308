# LCM types are the contract between components; C++ bindings are generated at build time.
file(GLOB CHORE_LCM_TYPES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
set(GEN_DIR ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(GEN_HEADERS)
foreach(f ${CHORE_LCM_TYPES})
  get_filename_component(n ${f} NAME_WE)
  list(APPEND GEN_HEADERS ${GEN_DIR}/chore_msgs/${n}.hpp)
endforeach()
add_custom_command(
  OUTPUT ${GEN_HEADERS}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${GEN_DIR}
  COMMAND ${LCM_GEN} --cpp --cpp-hpath ${GEN_DIR} ${CHORE_LCM_TYPES}
  DEPENDS ${CHORE_LCM_TYPES}
  COMMENT "lcm-gen --cpp messages/*.lcm")
add_custom_target(chore_msgs_gen DEPENDS ${GEN_HEADERS})

# The type definitions compiled in, for wire::check (checked decoding): configure runs again
# when a .lcm file changes.
set(LCM_SOURCES_CPP ${CMAKE_CURRENT_BINARY_DIR}/lcm_sources.cpp)
set(body "// generated from messages/*.lcm by messages/CMakeLists.txt\nnamespace chore::wire {\nextern const char* const kLcmSources[] = {\n")
set(count 0)
foreach(f ${CHORE_LCM_TYPES})
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${f})
  file(READ ${f} text)
  string(APPEND body "R\"chore_lcm(${text})chore_lcm\",\n")
  math(EXPR count "${count} + 1")
endforeach()
string(APPEND body "nullptr};\nextern const int kLcmSourceCount = ${count};\n}\n")
file(WRITE ${LCM_SOURCES_CPP}.tmp "${body}")
configure_file(${LCM_SOURCES_CPP}.tmp ${LCM_SOURCES_CPP} COPYONLY)

add_library(chore_msgs STATIC src/wire.cpp ${LCM_SOURCES_CPP})
add_dependencies(chore_msgs chore_msgs_gen)
target_include_directories(chore_msgs PUBLIC ${GEN_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(chore_msgs PUBLIC PkgConfig::LCM)
