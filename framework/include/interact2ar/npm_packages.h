// The npm packages the toolkit uses at run time (three.js for the browser viewer; the Khronos
// glTF validator for the tests), as listed in <data dir>/npm_packages.txt and fetched there by
// scripts/setup.sh. Nothing here touches the network.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "interact2ar/export.h"

namespace interact2ar {

// Folder the packages are unpacked under: $INTERACT2AR_NPM_CACHE, else ~/.cache/interact2ar/npm.
INTERACT2AR_API std::filesystem::path npm_cache_dir();

// The unpacked package folder (<cache>/<name>-<version>/package) of a listed package; nullopt,
// with `why` saying what is missing and how to get it, when it is not there. DataError for a
// name the list does not have.
INTERACT2AR_API std::optional<std::filesystem::path> npm_package_dir(const std::string& name, std::string* why = nullptr);

}  // namespace interact2ar
