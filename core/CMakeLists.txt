# core/: the physics, in four libraries with one-way dependencies (docs/architecture.md):
#   dem_engine <- dem_scene <- dem_analysis <- dem_run
# Each links only the rooms below it; none includes gRPC, protobuf or HDF5. The layering test
# (scripts/check-layering, run by ctest) also checks the #include lines against this order.
add_subdirectory(engine)
add_subdirectory(scene)
add_subdirectory(analysis)
add_subdirectory(run)
