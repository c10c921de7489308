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

add_library(chore_msgs STATIC src/wire.cpp src/bus.cpp ${LCM_SOURCES_CPP})
add_dependencies(chore_msgs chore_msgs_gen)
target_include_directories(chore_msgs PUBLIC ${GEN_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(chore_msgs PUBLIC PkgConfig::LCM)

# The same types for the tools people read LCM with: Python (lcm-gen --python; the classes'
# decode() needs only the standard library) always, and Java for lcm-spy and lcm-logplayer-gui
# when javac and LCM's Java library (Debian: liblcm-java) are there: build/messages/chore_msgs.jar.
set(PY_DIR ${CMAKE_CURRENT_BINARY_DIR}/python)
set(PY_FILES ${PY_DIR}/chore_msgs/__init__.py)
foreach(f ${CHORE_LCM_TYPES})
  get_filename_component(n ${f} NAME_WE)
  list(APPEND PY_FILES ${PY_DIR}/chore_msgs/${n}.py)
endforeach()
add_custom_command(
  OUTPUT ${PY_FILES}
  COMMAND ${CMAKE_COMMAND} -E make_directory ${PY_DIR}
  COMMAND ${LCM_GEN} --python --ppath ${PY_DIR} ${CHORE_LCM_TYPES}
  DEPENDS ${CHORE_LCM_TYPES}
  COMMENT "lcm-gen --python messages/*.lcm")
add_custom_target(chore_msgs_python ALL DEPENDS ${PY_FILES})

find_program(JAVAC javac)
find_program(JAR jar)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java NO_DEFAULT_PATH)
if(JAVAC AND JAR AND LCM_JAR)
  set(JAVA_DIR ${CMAKE_CURRENT_BINARY_DIR}/java)
  set(MSG_JAR ${CMAKE_CURRENT_BINARY_DIR}/chore_msgs.jar)
  add_custom_command(
    OUTPUT ${MSG_JAR}
    COMMAND ${CMAKE_COMMAND} -E remove_directory ${JAVA_DIR}
    COMMAND ${CMAKE_COMMAND} -E make_directory ${JAVA_DIR}/classes
    COMMAND ${LCM_GEN} --java --jpath ${JAVA_DIR}/src ${CHORE_LCM_TYPES}
    COMMAND sh -c "${JAVAC} -nowarn -cp ${LCM_JAR} -d ${JAVA_DIR}/classes ${JAVA_DIR}/src/chore_msgs/*.java"
    COMMAND ${JAR} cf ${MSG_JAR} -C ${JAVA_DIR}/classes .
    DEPENDS ${CHORE_LCM_TYPES}
    COMMENT "lcm-gen --java messages/*.lcm, javac, jar: chore_msgs.jar for lcm-spy")
  add_custom_target(chore_msgs_java ALL DEPENDS ${MSG_JAR})
  message(STATUS "chore: Java LCM types for lcm-spy: ${MSG_JAR}")
else()
  message(STATUS "chore: no javac or lcm.jar (Debian: liblcm-java): no Java LCM types for lcm-spy")
endif()
