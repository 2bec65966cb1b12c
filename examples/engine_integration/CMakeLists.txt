# An engine's view of polytile: its own Vulkan device, its own shaders, the runtime include
# from the installed package. Configure with -DCMAKE_PREFIX_PATH=<polytile install prefix>.
cmake_minimum_required(VERSION 3.22)
project(polytile_engine_integration LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(polytile CONFIG REQUIRED)
find_package(Vulkan REQUIRED)
find_path(STB_INCLUDE_DIR stb_image_write.h PATH_SUFFIXES stb REQUIRED)
find_program(GLSLANG_VALIDATOR glslangValidator REQUIRED)

# Our shaders, compiled at build time against the installed include; SPIR-V as C arrays.
set(spirv_headers)
foreach(stage vert frag)
  set(header ${CMAKE_CURRENT_BINARY_DIR}/mesh_${stage}.h)
  add_custom_command(
    OUTPUT ${header}
    COMMAND ${GLSLANG_VALIDATOR} -V --target-env vulkan1.2 -I${polytile_SHADER_DIR}
            --vn kMesh_${stage} --depfile ${header}.d -o ${header}
            ${CMAKE_CURRENT_SOURCE_DIR}/shaders/mesh.${stage}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/shaders/mesh.${stage}
    DEPFILE ${header}.d
    COMMENT "Compiling mesh.${stage}"
    VERBATIM)
  list(APPEND spirv_headers ${header})
endforeach()

add_executable(engine_integration main.cpp ${spirv_headers})
target_include_directories(engine_integration PRIVATE ${CMAKE_CURRENT_BINARY_DIR} ${STB_INCLUDE_DIR})
target_link_libraries(engine_integration PRIVATE polytile::polytile Vulkan::Vulkan)
