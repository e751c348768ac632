add_executable(umbra umbra.cpp)
target_link_libraries(umbra PRIVATE umbra::scenarios CLI11::CLI11 umbra::warnings)
