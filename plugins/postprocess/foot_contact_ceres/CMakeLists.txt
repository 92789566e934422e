# Ceres (with Eigen) is only needed by this plugin: the framework does not link it.
find_package(Ceres REQUIRED)
interact2ar_add_plugin(interact2ar_postprocess_foot_contact_ceres
  SOURCES foot_contact_ceres.cc register.cc
  LIBRARIES Ceres::ceres TBB::tbb)
add_dependencies(interact2ar_plugins interact2ar_postprocess_foot_contact_ceres)
