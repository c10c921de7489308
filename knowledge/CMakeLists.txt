# The object knowledge base: SQLite file, schema and migrations, validation, audit, resolution.
find_package(SQLite3 REQUIRED)
add_library(chore_knowledge STATIC src/schema.cpp src/knowledge.cpp)
target_include_directories(chore_knowledge PUBLIC include)
target_link_libraries(chore_knowledge PUBLIC chore_control nlohmann_json::nlohmann_json PRIVATE SQLite::SQLite3)
