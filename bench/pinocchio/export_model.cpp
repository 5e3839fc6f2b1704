// URDF -> Pinocchio model file, for harness.cpp.
//
// pinocchio::urdf::buildModel lives partly in the wheel's libpinocchio_parsers.so, which
// was compiled for baseline x86-64. A caller compiled with -march=native crashes in
// ~ModelTpl, freeing a pointer the library did not hand out that way (the object layouts
// agree, and -DEIGEN_MAX_ALIGN_BYTES=16 does not cure it; baseline flags do). So the URDF
// is parsed here, in a program built with the library's own (baseline) flags, and the
// model is handed to the -march=native harness through Pinocchio's binary serialization,
// which is exact and layout-independent.
//
// Usage: export_model URDF OUT_FILE   (fixed base; mimic joints as independent joints,
// Pinocchio's default)

#include <pinocchio/multibody.hpp>
#include <pinocchio/parsers/urdf.hpp>
#include <pinocchio/serialization.hpp>

#include <exception>
#include <iostream>

int main(int argc, char** argv) {
  if (argc != 3) {
    std::cerr << "usage: " << argv[0] << " URDF OUT_FILE\n";
    return 2;
  }
  try {
    pinocchio::Model model;
    pinocchio::urdf::buildModel(argv[1], model, /*verbose=*/false, /*mimic=*/false);
    model.saveToBinary(argv[2]);
    std::cerr << "export_model: " << argv[1] << ": " << model.name << ", nq " << model.nq
              << ", nv " << model.nv << ", " << model.njoints - 1 << " joints\n";
  } catch (const std::exception& e) {
    std::cerr << "export_model: " << argv[1] << ": " << e.what() << "\n";
    return 1;
  }
  return 0;
}
