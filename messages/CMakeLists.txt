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
add_library(chore_msgs INTERFACE)
add_dependencies(chore_msgs chore_msgs_gen)
target_include_directories(chore_msgs INTERFACE ${GEN_DIR})
target_link_libraries(chore_msgs INTERFACE PkgConfig::LCM)
