// The knowledge base: Table 7.1 exactly, edits that persist, invalid edits that change nothing,
// concurrent editors and readers, round trips, undo, migrations from every earlier version.
#include <gtest/gtest.h>

#include "test_util.hpp"
#include <sqlite3.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "chore/text.hpp"
#include <sstream>

#include "chore/knowledge.hpp"
#include "chore/nodes.hpp"

using nlohmann::json;
using namespace chore;
using namespace chore::kb;
namespace fs = std::filesystem;

namespace {

std::string tmpDir(const std::string& name) {
  const std::string d = std::string(CHORE_TEST_TMP) + "/kb_" + name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

std::string slurp(const std::string& path) {
  std::ifstream f(path);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

CmdResult kbCmd(const std::string& db, const std::string& args) {
  return sh(std::string(CHORE_BIN) + " kb --kb " + db + " " + args);
}

std::string dump(const std::string& db) { return sh("sqlite3 " + db + " .dump").out; }
std::string dataDump(const std::string& db) {
  return sh("sqlite3 " + db + " \"SELECT * FROM entities ORDER BY name; SELECT * FROM params ORDER BY entity, key;\"").out;
}

json vals(const json& show, const std::string& dotted) {
  const json* n = &show["params"];
  std::stringstream ss(dotted);
  std::string part;
  while (std::getline(ss, part, '.')) n = &(*n)[part];
  return (*n)["value"];
}

}  // namespace

TEST(Knowledge, SeedIsTable71Exactly) {
  const std::string db = tmpDir("seed") + "/kb.sqlite";
  struct Row {
    const char* chore;
    json actuators, hierarchy, ktra, krot, flo, fhi;
  };
  const std::vector<Row> table = {
      {"clean_mug", {"right_arm", "left_arm", "torso"},
       {"cartesian_impedance", "joint_impedance", "end_stops", "singularity_avoidance"},
       {400, 400, 800}, {30, 30, 60}, {-20, -20, -20}, {20, 20, 20}},
      {"wipe_window", {"right_arm", "torso", "base"},
       {"cartesian_impedance", "self_collision_avoidance", "singularity_avoidance", "joint_impedance", "end_stops"},
       {100, 500, 1000}, {500, 10, 10}, {"-inf", "-inf", "-inf"}, {10, "inf", "inf"}},
      {"sweep_floor", {"right_arm", "left_arm", "torso", "base"},
       {"cartesian_impedance", "self_collision_avoidance", "joint_impedance", "end_stops", "singularity_avoidance"},
       {1000, 500, 300}, {200, 10, 500}, {"-inf", "-inf", -10}, {"inf", "inf", "inf"}},
  };
  for (const auto& r : table) {
    const CmdResult c = kbCmd(db, std::string("show ") + r.chore + " --json -");
    ASSERT_EQ(c.code, 0) << c.err;
    const json j = json::parse(c.out);
    EXPECT_EQ(vals(j, "actuators"), r.actuators) << r.chore;
    EXPECT_EQ(vals(j, "hierarchy"), r.hierarchy) << r.chore;
    EXPECT_EQ(vals(j, "cartesian.stiffness.translational"), r.ktra) << r.chore;
    EXPECT_EQ(vals(j, "cartesian.stiffness.rotational"), r.krot) << r.chore;
    EXPECT_EQ(vals(j, "cartesian.force_limit.lower"), r.flo) << r.chore;
    EXPECT_EQ(vals(j, "cartesian.force_limit.upper"), r.fhi) << r.chore;
    EXPECT_EQ(j["params"]["cartesian"]["stiffness"]["translational"]["unit"], "N/m");
  }
  EXPECT_EQ(kbCmd(db, "validate").code, 0);
}

TEST(Knowledge, EditsPersistAcrossProcessesAndSqliteReadsTheFile) {
  const std::string db = tmpDir("persist") + "/kb.sqlite";
  CmdResult c = kbCmd(db, "set wipe_window.cartesian.force_limit.upper '8 , inf, inf N' wipe_window.path.speed '0.2 m/s'");
  ASSERT_EQ(c.code, 0) << c.err;
  c = kbCmd(db, "get wipe_window.cartesian.force_limit.upper");
  EXPECT_EQ(c.out, "[8, inf, inf] N\n");
  c = kbCmd(db, "get wipe_window.path.speed --json -");
  EXPECT_DOUBLE_EQ(json::parse(c.out)["value"].get<double>(), 0.2);
  const CmdResult s = sh("sqlite3 " + db + " \"SELECT value, unit FROM params WHERE entity='wipe_window' AND key='path.speed'\"");
  EXPECT_EQ(s.out, "0.2|m/s\n");
  EXPECT_EQ(sh("sqlite3 " + db + " 'PRAGMA journal_mode'").out, "wal\n");
  // the audit trail names the key, old and new (newest first)
  c = kbCmd(db, "history wipe_window --json -");
  const json h = json::parse(c.out);
  ASSERT_GE(h.size(), 2u);
  EXPECT_EQ(h.front()["key"], "wipe_window.path.speed");
  EXPECT_EQ(h.front()["old"], "0.15");
  EXPECT_EQ(h.front()["new"], "0.2");
}

TEST(Knowledge, InvalidEditsExitTwoAndChangeNothing) {
  const std::string dir = tmpDir("invalid"), db = dir + "/kb.sqlite";
  ASSERT_EQ(kbCmd(db, "list").code, 0);
  std::ofstream(dir + "/broken.json") << "{\"entities\": {\"x\": ";
  std::ofstream(dir + "/half.json") << R"({"entities": {
      "wipe_window": {"kind": "chore", "class": "wiping", "params": {"path.speed": {"value": 0.3, "unit": "m/s"}}},
      "sweep_floor": {"kind": "chore", "class": "sweeping", "params": {"cartesian.damping_ratio": {"value": 7, "unit": "-"}}}}})";
  std::ofstream(dir + "/units.json") << R"({"entities": {
      "wipe_window": {"kind": "chore", "class": "wiping", "params": {"path.speed": {"value": 30, "unit": "cm/s"}}}}})";
  std::ofstream(dir + "/bad.yaml") << "entities:\n  mug: [unclosed\n";
  {  // 524 bytes of nested aliases: 9^9 strings when expanded
    std::ofstream f(dir + "/bomb.yaml");
    f << "a: &a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]\n";
    for (char c = 'b'; c <= 'i'; ++c) {
      f << c << ": &" << c << " [";
      for (int k = 0; k < 9; ++k) f << (k ? "," : "") << "*" << static_cast<char>(c - 1);
      f << "]\n";
    }
  }
  std::ofstream(dir + "/deep.yaml") << "entities: " << std::string(100, '[') << std::string(100, ']') << "\n";
  // a byte that is not UTF-8 in a YAML key (the fuzzer's: JSON's dump threw out of the import,
  // exit 1 with the raw library message), and in a value
  std::ofstream(dir + "/latin1.yaml") << "entities:\n  mug:\n    kind: target\n    description: caf\xe9\n";
  std::ofstream(dir + "/latin1_key.yaml") << "entities:\n  wipe_window:\n    params:\n      path.speed: {\xb5value: 1, unit: m/s}\n";
  {  // an integer beyond 64 bits: a number out of the range, never a wrapped one
    ASSERT_EQ(kbCmd(db, "export --format yaml " + dir + "/export.yaml").code, 0);
    std::ifstream in(dir + "/export.yaml");
    std::stringstream ss;
    ss << in.rdbuf();
    std::string t = ss.str();
    const size_t at = t.find("value: 0.4", t.find("pickup_turn:"));
    ASSERT_NE(at, std::string::npos);
    t.replace(at, 10, "value: 18446744073709551621");
    std::ofstream(dir + "/huge.yaml") << t;
  }
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"set wipe_window.cartesian.damping_ratio nan", "NaN"},
      {"set wipe_window.cartesian.stiffness.translational -100,500,1000", "outside"},
      {"set wipe_window.nosuch 1", "unknown key"},
      {"set nosuch.mass 1", "unknown object"},
      {"set wipe_window.cartesian.force_limit.lower 5,0,0", "outside"},
      {"set wipe_window.hierarchy cartesian_impedance,warp_drive", "unknown task"},
      {"set wipe_window.hierarchy cartesian_impedance,end_stops,end_stops", "duplicate priority"},
      {"set wipe_window.cartesian.stiffness.translational '100 Nm/rad'", "not a number"},
      {"set wipe_window.cartesian.stiffness.translational 300", "one per axis; for the same on every axis give '300, 300, 300'"},
      {"set wipe_window.path.sped 0.2", "did you mean path.speed?"},
      {"set wipe_window.path.speed 0.3 wipe_window.cartesian.damping_ratio 5", "damping_ratio"},
      {"set wipe_window.tool no_such_tool", "does not exist"},
      {"set sweep_floor.work_posture 0.6,0.3,1.1", "expects 10 values"},
      {"set sweep_floor.work_posture 0,0,0,0,0,0,0,0,0,nan", "NaN"},
      {"set sweep_floor.path.hand_clearance -0.01", "outside"},
      {"remove window_wiper", "does not exist"},
      {"rename window_wiper broom", "exists already"},
      {"set wipe_window.target_class shelf", "no tool-path pattern"},
      {"add Bad-Name --kind tool --class wiper", "name must match"},
      {"import " + dir + "/broken.json", "neither JSON nor YAML"},
      {"import " + dir + "/half.json", "damping_ratio"},
      {"import " + dir + "/units.json", "cm/s"},
      {"import " + dir + "/bad.yaml", "neither JSON nor YAML"},
      {"import " + dir + "/missing.json", "cannot read"},
      {"import " + dir + "/bomb.yaml", "nested aliases"},
      {"import " + dir + "/deep.yaml", "nested deeper than 64"},
      {"import " + dir + "/huge.yaml", "1.84467e+19 outside"},
      {"import " + dir + "/latin1.yaml", "'caf\\xe9' is not valid UTF-8"},
      {"import " + dir + "/latin1_key.yaml", "'\\xb5value' is not valid UTF-8"},
      {"show nosuch", "unknown object"},
  };
  const std::string before = dump(db);
  ASSERT_FALSE(before.empty());
  for (const auto& [args, expect] : cases) {
    const CmdResult c = kbCmd(db, args);
    EXPECT_EQ(c.code, 2) << args << ": " << c.err;
    EXPECT_NE(c.err.find(expect), std::string::npos) << args << " said: " << c.err;
    EXPECT_EQ(std::count(c.err.begin(), c.err.end(), '\n'), 1) << args << " said: " << c.err;
    EXPECT_EQ(dump(db), before) << args << " changed the database";
  }
  EXPECT_EQ(sh("sqlite3 " + db + " 'PRAGMA integrity_check'").out, "ok\n");
  // read-only database
  CmdResult ro = kbCmd("'file:" + db + "?mode=ro'", "set wipe_window.path.speed 0.2");
  EXPECT_EQ(ro.code, 2);
  EXPECT_NE(ro.err.find("read-only"), std::string::npos) << ro.err;
  EXPECT_EQ(kbCmd("'file:" + db + "?mode=ro'", "get wipe_window.path.speed").code, 0);  // reading works
  // locked by another writer
  sqlite3* other = nullptr;
  ASSERT_EQ(sqlite3_open(db.c_str(), &other), SQLITE_OK);
  ASSERT_EQ(sqlite3_exec(other, "BEGIN IMMEDIATE", nullptr, nullptr, nullptr), SQLITE_OK);
  const CmdResult locked = sh("CHORE_KB_BUSY_MS=200 " + std::string(CHORE_BIN) + " kb --kb " + db + " set wipe_window.path.speed 0.2");
  EXPECT_EQ(locked.code, 2);
  EXPECT_NE(locked.err.find("locked"), std::string::npos) << locked.err;
  sqlite3_exec(other, "ROLLBACK", nullptr, nullptr, nullptr);
  sqlite3_close(other);
  EXPECT_EQ(dump(db), before);
  // not a database at all
  std::ofstream(dir + "/junk.sqlite") << "this is not a database, just some text that is long enough........";
  const CmdResult junk = kbCmd(dir + "/junk.sqlite", "list");
  EXPECT_EQ(junk.code, 2);
  EXPECT_NE(junk.err.find("not a valid SQLite database"), std::string::npos) << junk.err;
}

// Two processes edit (each edit sets two keys that must agree) while a third resolves
// configurations, for 10 s: no update is lost, no read sees half an edit.
TEST(Knowledge, ConcurrentEditorsAndReader) {
  const std::string dir = tmpDir("concurrent"), db = dir + "/kb.sqlite";
  { KnowledgeBase kb(db); }
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  auto writer = [&](const std::string& chore, const std::string& user) {
    setenv("CHORE_USER", user.c_str(), 1);
    long n = 0, busy = 0;
    try {
      KnowledgeBase kb(db);
      while (std::chrono::steady_clock::now() < until) {
        const std::string k = std::to_string(n + 1);
        try {
          const std::string r = std::to_string((n + 1) / 10.0);
          kb.set({{chore + ".cartesian.stiffness.translational", k + "," + k + "," + k}, {chore + ".cartesian.stiffness.rotational", r + "," + r + "," + r}});
          ++n;  // committed
          usleep(1000);  // an editor, not a tight loop: SQLite's lock is not fair to spinning writers
        } catch (const KbError& e) {
          if (e.kind != KbError::Locked) throw;
          ++busy;  // the edit did not happen and the editor was told so: not a lost update
        }
      }
    } catch (const std::exception& e) {
      std::ofstream(dir + "/" + user + ".error") << e.what();
      _exit(3);
    }
    std::ofstream(dir + "/" + user + ".count") << n << " " << busy;
    _exit(0);
  };
  auto reader = [&] {
    long reads = 0, torn = 0;
    try {
    KnowledgeBase kb(db);
    while (std::chrono::steady_clock::now() < until) {
      for (const char* c : {"wipe_window", "sweep_floor"}) {
        const ResolvedChore r = kb.resolve(c);
        const double kt = r.params.at("cartesian.stiffness.translational").vec[0];
        const double kr = r.params.at("cartesian.stiffness.rotational").vec[0];
        const bool initial = (kt == 100 && kr == 500) || (kt == 1000 && kr == 200);  // Table 7.1
        if (!initial && std::abs(kr - kt / 10.0) > 1e-9) ++torn;
        ++reads;
      }
    }
    } catch (const std::exception& e) {
      std::ofstream(dir + "/reader.error") << e.what();
      _exit(3);
    }
    std::ofstream(dir + "/reader.count") << reads << " " << torn;
    _exit(0);
  };
  std::vector<pid_t> kids;
  for (int k = 0; k < 3; ++k) {
    const pid_t pid = fork();
    ASSERT_GE(pid, 0);
    if (pid == 0) {
      if (k == 0) writer("wipe_window", "writer_a");
      if (k == 1) writer("sweep_floor", "writer_b");
      reader();
    }
    kids.push_back(pid);
  }
  for (pid_t p : kids) {
    int st = 0;
    waitpid(p, &st, 0);
    EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0);
  }
  for (const char* who : {"writer_a", "writer_b", "reader"}) EXPECT_EQ(slurp(dir + "/" + who + ".error"), "") << who;
  long na = 0, nb = 0, reads = 0, torn = 0;
  std::ifstream(dir + "/writer_a.count") >> na;
  std::ifstream(dir + "/writer_b.count") >> nb;
  std::ifstream(dir + "/reader.count") >> reads >> torn;
  EXPECT_GT(na, 20);
  EXPECT_GT(nb, 20);
  EXPECT_GT(reads, 20);
  EXPECT_EQ(torn, 0);
  KnowledgeBase kb(db);
  EXPECT_EQ(kb.get("wipe_window").at("cartesian.stiffness.translational").vec[0], na);
  EXPECT_EQ(kb.get("sweep_floor").at("cartesian.stiffness.translational").vec[0], nb);
  // every edit is in the audit trail: one transaction per edit and writer
  long txa = 0, txb = 0;
  std::set<long> seen;
  for (const auto& r : kb.history()) {
    if (seen.insert(r.txn).second) {
      if (r.user == "writer_a") ++txa;
      if (r.user == "writer_b") ++txb;
    }
  }
  EXPECT_EQ(txa, na);
  EXPECT_EQ(txb, nb);
}

TEST(Knowledge, ExportImportRoundTripsToAnIdenticalDatabase) {
  const std::string dir = tmpDir("roundtrip"), a = dir + "/a.sqlite", b = dir + "/b.sqlite", c = dir + "/c.sqlite";
  ASSERT_EQ(kbCmd(a, "set broom.pickup_distance 1.1 wipe_window.cartesian.force_limit.upper 12,inf,inf").code, 0);
  ASSERT_EQ(kbCmd(a, "add bathroom_window --kind target --class window --set position=5,0.05,1.5 --set surface_normal=0,1,0").code, 0);
  for (const auto& [db, fmt] : std::vector<std::pair<std::string, std::string>>{{b, "json"}, {c, "yaml"}}) {
    const std::string file = dir + "/export." + fmt;
    ASSERT_EQ(kbCmd(a, "export --format " + fmt + " " + file).code, 0);
    const CmdResult imp = kbCmd(db, "import " + file);
    ASSERT_EQ(imp.code, 0) << imp.err;
    EXPECT_EQ(dataDump(db), dataDump(a)) << fmt;
    // a dry run of the same file changes nothing more
    const CmdResult dry = kbCmd(db, "import --dry-run " + file + " --json -");
    EXPECT_EQ(json::parse(dry.out)["changed"].size(), 0u);
  }
  EXPECT_EQ(kbCmd(b, "export -").out, kbCmd(a, "export -").out);
}

TEST(Knowledge, UndoRestoresExactly) {
  const std::string db = tmpDir("undo") + "/kb.sqlite";
  ASSERT_EQ(kbCmd(db, "list").code, 0);
  const std::string d0 = dataDump(db);
  ASSERT_EQ(kbCmd(db, "set wipe_window.cartesian.stiffness.rotational 123.456789,10,10").code, 0);
  const std::string d1 = dataDump(db);
  EXPECT_NE(d1, d0);
  ASSERT_EQ(kbCmd(db, "rename window_wiper squeegee").code, 0);
  EXPECT_EQ(kbCmd(db, "get wipe_window.tool").out, "squeegee\n");  // references follow
  ASSERT_EQ(kbCmd(db, "remove clean_mug").code, 0);
  ASSERT_EQ(kbCmd(db, "undo").code, 0);  // clean_mug back
  ASSERT_EQ(kbCmd(db, "undo").code, 0);  // the rename
  EXPECT_EQ(dataDump(db), d1);
  ASSERT_EQ(kbCmd(db, "undo").code, 0);  // the stiffness
  EXPECT_EQ(dataDump(db), d0);
  // history marks them undone
  const json h = json::parse(kbCmd(db, "history --all --json -").out);
  int undone = 0;
  for (const auto& r : h) undone += r["undone"].get<bool>();
  EXPECT_GT(undone, 3);
}

TEST(Knowledge, MigratesFromEveryEarlierVersion) {
  const int latest = KnowledgeBase::latestSchemaVersion();
  ASSERT_GE(latest, 2);
  for (int v = 1; v < latest; ++v) {
    const std::string db = tmpDir("migrate" + std::to_string(v)) + "/kb.sqlite";
    KnowledgeBase::createAtVersion(db, v);
    sqlite3* h = nullptr;
    ASSERT_EQ(sqlite3_open(db.c_str(), &h), SQLITE_OK);
    ASSERT_EQ(sqlite3_exec(h,
                           "INSERT INTO entities(name, kind, class) VALUES('old_wiper', 'tool', 'wiper');"
                           "INSERT INTO params VALUES('old_wiper', 'mass', '0.5', 'kg');",
                           nullptr, nullptr, nullptr),
              SQLITE_OK);
    if (v >= 2) {
      ASSERT_EQ(sqlite3_exec(h, "INSERT INTO audit(txn, time, user, key, old_value, new_value, unit) VALUES(1, 't', 'u', 'old_wiper.mass', NULL, '0.5', 'kg')",
                             nullptr, nullptr, nullptr),
                SQLITE_OK);
    }
    sqlite3_close(h);
    KnowledgeBase kb(db);
    EXPECT_EQ(kb.schemaVersion(), latest) << "from " << v;
    EXPECT_EQ(kb.get("old_wiper").at("mass").num, 0.5) << "from " << v;
    // the audit row of the old version survives; the keys it lacked got their defaults
    const auto hist = kb.history("old_wiper");
    ASSERT_FALSE(hist.empty());
    EXPECT_EQ(hist.front().key, v >= 2 ? "old_wiper.mass" : "old_wiper.carry_direction");  // the first key filled in
    EXPECT_EQ(kb.get("old_wiper").at("tcp_offset").vec.size(), 3u);
    EXPECT_TRUE(kb.validate().empty()) << kb.validate().front();
    // and the migrated database takes edits (the old entity gets its missing keys)
    std::map<std::string, std::string> none;
    kb.add("new_target", "target", "shelf", none);
    EXPECT_EQ(kb.get("new_target").cls, "shelf");
  }
}

TEST(Knowledge, ResolvesAChoreIntoAValidControllerConfiguration) {
  const std::string db = tmpDir("resolve") + "/kb.sqlite";
  KnowledgeBase kb(db);
  const ResolvedChore r = kb.resolve("wipe_window");
  EXPECT_EQ(r.tool, "window_wiper");
  EXPECT_TRUE(r.targets.empty());  // the objects are the home's (data/homes), not the knowledge base's
  EXPECT_EQ(r.steps.front(), "fetch_tool");
  const ControllerConfig c = r.controllerConfig();
  ASSERT_EQ(c.cartesian.size(), 1u);  // one arm
  EXPECT_EQ(c.cartesian[0].side, kRight);
  EXPECT_EQ(c.cartesian[0].k_tra, Eigen::Vector3d(100, 500, 1000));
  // Table 7.1's 10 N, less the headroom the controller keeps below it (cartesian.force_headroom)
  EXPECT_DOUBLE_EQ(c.cartesian[0].wrench_upper[0], 10.0 * (1 - r.params.at("cartesian.force_headroom").num));
  EXPECT_DOUBLE_EQ(r.params.at("cartesian.force_limit.upper").vec[0], 10.0);
  EXPECT_TRUE(std::isinf(c.cartesian[0].wrench_upper[1]));
  EXPECT_TRUE(c.base_active);
  EXPECT_DOUBLE_EQ(c.tool_mass[kRight], 0.4);
  // Table 7.1's hierarchy for the window: Cartesian impedance, self-collision, singularity
  // avoidance, joint impedance, end stops, one level each, top first
  EXPECT_EQ(c.cartesian[0].level, 1);
  ASSERT_EQ(c.tasks.size(), 4u);
  EXPECT_EQ(c.tasks[0].type, "self_collision");
  EXPECT_EQ(c.tasks[0].level, 2);
  EXPECT_EQ(c.tasks[1].type, "singularity");
  EXPECT_EQ(c.tasks[2].type, "joint_impedance");
  EXPECT_EQ(c.tasks[3].type, "end_stops");
  EXPECT_EQ(c.tasks[3].level, 5);
  const Model model = loadUrdf(defaultUrdfPath());
  ControllerConfig withRef = c;
  for (auto& t : withRef.cartesian) t.ref_quat = Eigen::Quaterniond::Identity();
  EXPECT_EQ(validateConfig(withRef, model), "");
  // and as the LCM message the controller receives
  ControllerConfig back;
  std::string why;
  ASSERT_TRUE(configFromMsg(configToMsg(withRef), &back, &why)) << why;
  EXPECT_EQ(back.cartesian[0].k_rot, Eigen::Vector3d(500, 10, 10));
  EXPECT_EQ(kb.resolve("clean_mug").controllerConfig().cartesian.size(), 2u);  // both arms
  EXPECT_FALSE(kb.resolve("clean_mug").controllerConfig().base_active);
  EXPECT_THROW(kb.resolve("mug"), KbError);  // not a chore
  // by tool and target
  EXPECT_EQ(kb.resolveFor("window_wiper", "window").chore, "wipe_window");
  EXPECT_EQ(kb.resolveFor("", "floor").chore, "sweep_floor");
  EXPECT_THROW(kb.resolveFor("broom", "mug"), KbError);
  EXPECT_THROW(kb.resolveFor("", "window_wiper"), KbError);  // a tool, not a target
}

// A value may carry another unit of the key's kind: "18 cm/s" for a speed in m/s is 0.18 (it was
// "'18 c' is not a number in m/s": the key's own unit matched the end of "cm/s").
TEST(Knowledge, ValuesInOtherUnitsAreConverted) {
  const std::string dir = tmpDir("units"), db = dir + "/kb.sqlite";
  for (const auto& [args, value] : std::vector<std::pair<std::string, std::string>>{
           {"set wipe_window.path.speed '18 cm/s'", "0.18"},
           {"set wipe_window.path.speed '150 mm/s'", "0.15"},
           {"set broom.pickup_turn '90 deg'", "1.5707963267948966"},
           {"set wipe_window.cartesian.stiffness.translational '1, 5, 10 N/cm'", "[100.0,500.0,1000.0]"},
           {"set wipe_window.path.speed '0.2 m/s'", "0.2"}}) {
    const CmdResult r = kbCmd(db, args);
    ASSERT_EQ(r.code, 0) << args << ": " << r.err;
    const std::string key = args.substr(4, args.find(' ', 4) - 4);
    const CmdResult g = kbCmd(db, "get " + key + " --json -");
    ASSERT_EQ(g.code, 0) << g.err;
    EXPECT_NE(g.out.find("\"value\":" + value), std::string::npos) << args << " -> " << g.out;
  }
  EXPECT_EQ(kbCmd(db, "set wipe_window.path.speed '18 cm'").code, 2);  // a length is not a speed
}

// history: one key's edits (it printed nothing, exit 0), newest first, the last 20 unless
// --limit or --all (the ~230 seeding rows came first); undo N reverts the last N edits (it was a
// usage error).
TEST(Knowledge, HistoryOfAKeyNewestFirstAndUndoN) {
  const std::string dir = tmpDir("history"), db = dir + "/kb.sqlite";
  for (const char* v : {"0.2", "0.25"}) ASSERT_EQ(kbCmd(db, std::string("set wipe_window.path.speed ") + v).code, 0);
  ASSERT_EQ(kbCmd(db, "set wipe_window.path.overlap 0.3").code, 0);
  const CmdResult h = kbCmd(db, "history wipe_window.path.speed --json -");
  ASSERT_EQ(h.code, 0) << h.err;
  const json rows = json::parse(h.out);
  ASSERT_EQ(rows.size(), 3u) << h.out;  // seeded, 0.2, 0.25
  EXPECT_EQ(rows[0]["new"], "0.25");
  EXPECT_EQ(rows[1]["new"], "0.2");
  for (const auto& r : rows) EXPECT_EQ(r["key"], "wipe_window.path.speed");
  const json all = json::parse(kbCmd(db, "history --json -").out);
  EXPECT_EQ(all.size(), 20u);
  EXPECT_EQ(all[0]["key"], "wipe_window.path.overlap");
  EXPECT_GT(json::parse(kbCmd(db, "history --all --json -").out).size(), 150u);  // the seeding's rows too
  EXPECT_EQ(json::parse(kbCmd(db, "history --limit 2 --json -").out).size(), 2u);
  EXPECT_EQ(kbCmd(db, "history wipe_window.nosuch").code, 2);
  ASSERT_EQ(kbCmd(db, "undo 2").code, 0);
  EXPECT_NE(kbCmd(db, "get wipe_window.path.speed").out.find("0.2 m/s"), std::string::npos);
  EXPECT_NE(kbCmd(db, "get wipe_window.path.overlap").out.find("0.2"), std::string::npos);
  EXPECT_EQ(kbCmd(db, "undo two").code, 2);
}

// ---- figures for people (chore/text.hpp)

TEST(Text, EventsInWords) {
  using nlohmann::json;
  EXPECT_EQ(chore::eventInWords("phase", {{"name", "drive"}, {"status", "start"}}), "phase start");
  EXPECT_EQ(chore::eventInWords("phase", {{"name", "drive"}, {"status", "done"}, {"duration_s", 23.008000000000003}}),
            "phase done; duration 23.01 s");
  EXPECT_EQ(chore::eventInWords("decision", {{"action", "raise the stiffness"}, {"from_N_per_m", 500.0}, {"to_N_per_m", 1000.0}}),
            "decision: raise the stiffness; from 500 N/m; to 1000 N/m");
  // a pose's heading wrapped, a point, a nested object with its units, yes/no, none
  EXPECT_EQ(chore::eventInWords("drive_contact", {{"at", {1.23456, 2.0, 0.5}}, {"mapped", false}, {"volume", "torso"}}),
            "drive contact: at (1.235, 2, 0.5); mapped no; volume torso");
  EXPECT_EQ(chore::inWords({{"base", {1.0, 2.0, -4.312692872615876}}}), "base (1, 2, 1.97)");
  EXPECT_EQ(chore::inWords({{"contact_peaks_N", {{"torso", 20.0}}}, {"d_min_env", nullptr}}), "contact peaks (torso 20 N); d min env none");
  EXPECT_EQ(chore::eventInWords("controller_silent", json::object()), "controller silent");
  // no JSON in any of them
  EXPECT_EQ(chore::inWords({{"a", {{"b", {{"c", 1}}}}}}).find("{\""), std::string::npos);
}

// What errors show of input: control characters and bytes that are not UTF-8 escaped (so the
// text can go into JSON), well-formed UTF-8 kept, at most so many characters.
TEST(Text, PrintableEscapesWhatIsNotUtf8) {
  EXPECT_EQ(chore::printable("caf\xc3\xa9 \x1b[2J"), "caf\xc3\xa9 \\x1b[2J");
  EXPECT_EQ(chore::printable("caf\xe9"), "caf\\xe9");                   // Latin-1
  EXPECT_EQ(chore::printable("\xc0\xaf"), "\\xc0\\xaf");              // an overlong '/'
  EXPECT_EQ(chore::printable("\xed\xa0\x80"), "\\xed\\xa0\\x80");  // a surrogate
  EXPECT_EQ(chore::printable("\xe2\x82"), "\\xe2\\x82");              // cut short
  EXPECT_EQ(chore::printable(std::string(100, 'a'), 10), std::string(10, 'a') + "...");
  EXPECT_TRUE(chore::validUtf8("\xf0\x9f\xa7\xb9 sweep"));
  EXPECT_FALSE(chore::validUtf8("\xf4\x90\x80\x80"));  // beyond U+10FFFF
  EXPECT_NO_THROW((void)json(chore::printable("\xb5\xff\xfe")).dump());
}
