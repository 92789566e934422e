// Plugin loading: the real memory plugins, and every failure path, exercised with the broken
// libraries of tests/bad_plugins/.
#include <gtest/gtest.h>

#include "interact2ar/errors.h"
#include "interact2ar/memory_strategy.h"
#include "interact2ar/plugin_registry.h"
#include "interact2ar/plugin_abi.h"

namespace interact2ar {
namespace {

using nlohmann::json;

std::string bad(const std::string& name) { return std::string(BAD_PLUGIN_DIR) + "/" + name + ".so"; }

// The PluginError message from loading `path` into a registry that already holds the real plugins.
std::string load_error(const std::string& path, bool with_real_plugins = false) {
  PluginRegistry registry;
  if (with_real_plugins) registry.load_directory(PLUGIN_DIR);
  try {
    registry.load_library(path);
  } catch (const PluginError& e) {
    return e.what();
  }
  return "";
}

TEST(PluginRegistry, LoadsEveryShippedPluginFromItsOwnLibrary) {
  PluginRegistry registry;
  registry.load_directory(PLUGIN_DIR);
  EXPECT_EQ(registry.ids(PluginKind::kMemory),
            (std::vector<std::string>{"memory.mixed", "memory.none", "memory.regular"}));
  EXPECT_EQ(registry.ids(PluginKind::kDenoiser), (std::vector<std::string>{"denoiser.intergen", "denoiser.multihead"}));
  EXPECT_EQ(registry.ids(PluginKind::kTextEncoder), (std::vector<std::string>{"text_encoder.glove_transformer"}));
  EXPECT_EQ(registry.ids(PluginKind::kPostprocess), (std::vector<std::string>{"postprocess.foot_contact_ceres"}));
  std::set<std::string> libraries;
  for (const PluginEntry* e : registry.list()) libraries.insert(e->library);
  EXPECT_EQ(registry.ids(PluginKind::kEvaluator),
            (std::vector<std::string>{"evaluator.positions_body", "evaluator.positions_full", "evaluator.positions_hands", "evaluator.rotations"}));
  EXPECT_EQ(registry.ids(PluginKind::kBaseline), (std::vector<std::string>{"baseline.intermask", "baseline.retrieval", "baseline.t2m"}));
  EXPECT_EQ(libraries.size(), 14u);
}

TEST(PluginRegistry, LoadingTheSameLibraryTwiceIsHarmless) {
  PluginRegistry registry;
  registry.load_library(MEMORY_REGULAR_PLUGIN);
  EXPECT_NO_THROW(registry.load_library(MEMORY_REGULAR_PLUGIN));
  EXPECT_EQ(registry.ids().size(), 1u);
}

TEST(PluginRegistry, CreatesFromIdOrObjectAndRecordsResolvedConfig) {
  PluginRegistry registry;
  registry.load_directory(PLUGIN_DIR);
  auto none = registry.create_as<MemoryStrategy>(json("memory.none"), "/m");
  EXPECT_EQ(none->size(), 0);
  auto regular = registry.create_as<MemoryStrategy>(json{{"type", "memory.regular"}, {"short_frames", 4}}, "/m");
  EXPECT_EQ(regular->size(), 4);
  EXPECT_EQ(regular->config(), (json{{"type", "memory.regular"}, {"short_frames", 4}}));
  EXPECT_EQ(registry.resolve(json("memory.mixed"), "/m", PluginKind::kMemory),
            (json{{"type", "memory.mixed"}, {"short_frames", 15}, {"long_frames", 45}, {"stride", 5}}));
  const json doc = registry.describe_options("memory.mixed");
  EXPECT_EQ(doc["stride"]["default"], 5);
  EXPECT_EQ(doc["stride"]["bounds"], ">= 1");
}

TEST(PluginRegistry, ObjectsOutliveTheRegistryThatMadeThem) {
  std::unique_ptr<MemoryStrategy> strategy;
  {
    PluginRegistry registry;
    registry.load_library(MEMORY_REGULAR_PLUGIN);
    strategy = registry.create_as<MemoryStrategy>(json("memory.regular"), "");
  }
  // The library stays loaded: calling into the object (its vtable lives there) still works.
  EXPECT_EQ(strategy->offsets().size(), 15u);
}

TEST(PluginRegistry, UnknownIdsSuggestTheNearestKnownIds) {
  PluginRegistry registry;
  registry.load_directory(PLUGIN_DIR);
  try {
    registry.create(json{{"type", "memory.mixd"}}, "/generation/memory", PluginKind::kMemory);
    FAIL();
  } catch (const PluginError& e) {
    EXPECT_EQ(e.pointer(), "/generation/memory/type");
    EXPECT_NE(std::string(e.what()).find("unknown plugin id 'memory.mixd' (did you mean 'memory.mixed'?)"),
              std::string::npos) << e.what();
  }
  EXPECT_THROW(registry.create(json{{"short_frames", 3}}, "/m", PluginKind::kMemory), ConfigError);
  EXPECT_THROW(registry.create(json(3), "/m", PluginKind::kMemory), ConfigError);
}

TEST(PluginRegistry, WrongKindIsRefused) {
  PluginRegistry registry;
  registry.load_directory(PLUGIN_DIR);
  try {
    registry.create(json("memory.none"), "/model/denoiser", PluginKind::kDenoiser);
    FAIL();
  } catch (const PluginError& e) {
    EXPECT_NE(std::string(e.what()).find("'memory.none' is a memory plugin, expected a denoiser"),
              std::string::npos) << e.what();
  }
}

TEST(PluginRegistry, UnknownOptionIsAConfigErrorWithThePluginId) {
  PluginRegistry registry;
  registry.load_directory(PLUGIN_DIR);
  try {
    registry.create(json{{"type", "memory.regular"}, {"short", 3}}, "/g/memory", PluginKind::kMemory);
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.plugin_id(), "memory.regular");
    EXPECT_EQ(e.pointer(), "/g/memory/short");
  }
}

TEST(BrokenPlugins, MissingLibrary) {
  EXPECT_NE(load_error(bad("does_not_exist")).find("does not exist"), std::string::npos);
}

TEST(BrokenPlugins, FileThatIsNoLibrary) {
  const std::string msg = load_error(bad("garbage"));
  EXPECT_NE(msg.find("cannot load library"), std::string::npos) << msg;
  EXPECT_NE(msg.find("garbage.so"), std::string::npos) << msg;
}

TEST(BrokenPlugins, LibraryThatIsNoPlugin) {
  const std::string msg = load_error(bad("bad_not_a_plugin"));
  EXPECT_NE(msg.find("is not an interact2ar plugin: it exports no 'interact2ar_plugin_abi_descriptor'"),
            std::string::npos) << msg;
}

TEST(BrokenPlugins, EachDescriptorMismatchNamesTheField) {
  EXPECT_NE(load_error(bad("bad_wrong_magic")).find("descriptor magic 0xdeadbeef"), std::string::npos);
  const std::string abi = "plugin ABI version " + std::to_string(INTERACT2AR_PLUGIN_ABI_VERSION + 1) + ", host " + std::to_string(INTERACT2AR_PLUGIN_ABI_VERSION);
  EXPECT_NE(load_error(bad("bad_abi_version")).find(abi), std::string::npos);
  EXPECT_NE(load_error(bad("bad_cxx11_abi")).find("_GLIBCXX_USE_CXX11_ABI=0, host 1"), std::string::npos);
  EXPECT_NE(load_error(bad("bad_torch_version")).find("libtorch 1.14.0, host 1.13.0"), std::string::npos)
      << load_error(bad("bad_torch_version"));
  EXPECT_NE(load_error(bad("bad_json_version")).find("nlohmann-json"), std::string::npos);
}

TEST(BrokenPlugins, MissingEntryPoint) {
  EXPECT_NE(load_error(bad("bad_no_register")).find("no 'interact2ar_register_plugins' entry point"),
            std::string::npos);
}

TEST(BrokenPlugins, RegistrationThatThrowsOrRegistersNothing) {
  EXPECT_NE(load_error(bad("bad_registration_throws")).find("deliberate failure during registration"),
            std::string::npos);
  EXPECT_NE(load_error(bad("bad_registers_nothing")).find("registers no plugins"), std::string::npos);
}

TEST(BrokenPlugins, DuplicateIdsAcrossAndWithinLibrariesNameTheLibraries) {
  const std::string across = load_error(bad("bad_duplicate_real"), /*with_real_plugins=*/true);
  EXPECT_NE(across.find("duplicate plugin id 'memory.regular'"), std::string::npos) << across;
  EXPECT_NE(across.find("interact2ar_memory_regular.so"), std::string::npos) << across;
  EXPECT_NE(across.find("bad_duplicate_real.so"), std::string::npos) << across;
  EXPECT_NE(load_error(bad("bad_duplicate_within")).find("registered twice"), std::string::npos);
}

TEST(BrokenPlugins, IdWhosePrefixIsNotItsKind) {
  EXPECT_NE(load_error(bad("bad_wrong_kind_prefix")).find("ids of that kind must look like 'memory.<name>'"),
            std::string::npos);
}

TEST(BrokenPlugins, RejectedLibraryAddsNothing) {
  PluginRegistry registry;
  EXPECT_THROW(registry.load_library(bad("bad_duplicate_within")), PluginError);
  EXPECT_TRUE(registry.ids().empty());
}

TEST(BrokenPlugins, FactoryThatThrowsBecomesAPluginErrorWithTheId) {
  PluginRegistry registry;
  registry.load_library(bad("bad_factory_throws"));
  try {
    registry.create(json("memory.explodes"), "/generation/memory", PluginKind::kMemory);
    FAIL();
  } catch (const PluginError& e) {
    EXPECT_EQ(e.plugin_id(), "memory.explodes");
    EXPECT_NE(std::string(e.what()).find("plugin factory failed: deliberate failure in the factory"),
              std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace interact2ar
