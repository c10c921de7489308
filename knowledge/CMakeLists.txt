# The object knowledge base: SQLite file, schema and migrations, validation, audit, resolution;
# and the home description (the instances of one home, a JSON file).
find_package(SQLite3 REQUIRED)
add_library(chore_knowledge STATIC src/schema.cpp src/knowledge.cpp src/home.cpp src/home_generate.cpp src/text.cpp)
target_include_directories(chore_knowledge PUBLIC include)
target_compile_definitions(chore_knowledge PRIVATE CHORE_SOURCE_DIR="${CHORE_DATA_DIR}")
target_link_libraries(chore_knowledge PUBLIC chore_control nlohmann_json::nlohmann_json PRIVATE SQLite::SQLite3)
