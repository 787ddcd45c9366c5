// MeasurementStore records: users, scans with their files, reference values, deletion.
// Every test works on a real database file in its own temp state directory.
#include "storage/measurement_store.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "tests/storage/store_test_support.h"

namespace fm::storage {
namespace {

namespace fs = std::filesystem;
using test::TempDir;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto s = MeasurementStore::open(test::config_for(dir_.path()));
    ASSERT_TRUE(s) << s.error().message;
    store_.emplace(std::move(s).value());
  }
  MeasurementStore& store() { return *store_; }
  fs::path files_dir() const { return dir_.path() / "files"; }
  UserId add(const std::string& name, std::uint32_t owner = 1000) {
    auto id = store().add_user(test::sample_user(name, owner));
    EXPECT_TRUE(id) << id.error().message;
    return id ? *id : UserId{};
  }
  std::int64_t count(const std::string& sql) {
    test::RawDb raw(dir_.path() / "facemorph.db");
    return raw.integer(sql);
  }

  TempDir dir_;
  std::optional<MeasurementStore> store_;
};

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// ------------------------------------------------------------------------------------------
// Users

TEST_F(StoreTest, UserRoundTripsEveryField) {
  NewUser u = test::sample_user("Ana María", 1001);
  u.sex = "f";
  u.birth_year = 1984;
  u.height_m = 1.6712345678901234;
  const std::int64_t before = std::chrono::duration_cast<std::chrono::milliseconds>(
                                  std::chrono::system_clock::now().time_since_epoch()).count();
  auto id = store().add_user(u);
  ASSERT_TRUE(id) << id.error().message;
  const std::int64_t after = std::chrono::duration_cast<std::chrono::milliseconds>(
                                 std::chrono::system_clock::now().time_since_epoch()).count();
  auto got = store().get_user(*id);
  ASSERT_TRUE(got && got->has_value());
  const User& g = **got;
  EXPECT_EQ(g.id, *id);
  EXPECT_EQ(static_cast<const NewUser&>(g), u);
  EXPECT_TRUE(same_bits(*g.height_m, *u.height_m));
  EXPECT_GE(g.created_ms, before);
  EXPECT_LE(g.created_ms, after);

  // Optional fields absent stay absent.
  auto id2 = store().add_user(test::sample_user("bob", 4294967295u));
  ASSERT_TRUE(id2);
  auto g2 = store().get_user(*id2);
  ASSERT_TRUE(g2 && g2->has_value());
  EXPECT_EQ((*g2)->owner_uid, 4294967295u);
  EXPECT_FALSE((*g2)->sex || (*g2)->birth_year || (*g2)->height_m);

  auto none = store().get_user(UserId{9999});
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_value());
}

TEST_F(StoreTest, FindUserIsExactAndCaseSensitive) {
  const UserId a = add("Alice");
  auto found = store().find_user("Alice");
  ASSERT_TRUE(found && found->has_value());
  EXPECT_EQ((*found)->id, a);
  auto other_case = store().find_user("alice");
  ASSERT_TRUE(other_case);
  EXPECT_FALSE(other_case->has_value());
  auto prefix = store().find_user("Ali");
  ASSERT_TRUE(prefix);
  EXPECT_FALSE(prefix->has_value());
}

TEST_F(StoreTest, DisplayNamesAreUniqueCaseSensitively) {
  add("Alice");
  auto dup = store().add_user(test::sample_user("Alice", 2000));
  ASSERT_FALSE(dup);
  EXPECT_EQ(dup.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(dup.error().message.find("taken"), std::string::npos) << dup.error().message;
  EXPECT_TRUE(store().add_user(test::sample_user("alice")));  // other case: another name
}

TEST_F(StoreTest, UserValidation) {
  struct Case {
    const char* what;
    NewUser u;
  };
  auto with = [](auto f) {
    NewUser u = test::sample_user("valid");
    f(u);
    return u;
  };
  const Case bad[] = {
      {"empty name", with([](NewUser& u) { u.display_name = ""; })},
      {"65 bytes", with([](NewUser& u) { u.display_name = std::string(65, 'x'); })},
      {"invalid UTF-8", with([](NewUser& u) { u.display_name = "ab\xff"; })},
      {"truncated UTF-8", with([](NewUser& u) { u.display_name = "ab\xc3"; })},
      {"overlong UTF-8", with([](NewUser& u) { u.display_name = "\xc0\xaf"; })},
      {"newline", with([](NewUser& u) { u.display_name = "a\nb"; })},
      {"NUL", with([](NewUser& u) { u.display_name = std::string("a\0b", 3); })},
      {"sex", with([](NewUser& u) { u.sex = "x"; })},
      {"sex upper case", with([](NewUser& u) { u.sex = "F"; })},
      {"birth year low", with([](NewUser& u) { u.birth_year = 1899; })},
      {"birth year high", with([](NewUser& u) { u.birth_year = 2101; })},
      {"height low", with([](NewUser& u) { u.height_m = 0.49; })},
      {"height high", with([](NewUser& u) { u.height_m = 2.51; })},
      {"height NaN", with([](NewUser& u) { u.height_m = std::numeric_limits<double>::quiet_NaN(); })},
  };
  for (const Case& c : bad) {
    auto r = store().add_user(c.u);
    ASSERT_FALSE(r) << c.what;
    EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << c.what;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << c.what;
  }
  // Limits are inclusive; 64 bytes of multi-byte UTF-8 (32 x "é") is fine.
  std::string name64;
  for (int i = 0; i < 32; ++i) name64 += "\xc3\xa9";
  EXPECT_TRUE(store().add_user(with([&](NewUser& u) {
    u.display_name = name64;
    u.birth_year = 1900;
    u.height_m = 2.5;
  })));
  EXPECT_TRUE(store().add_user(with([](NewUser& u) {
    u.display_name = "\xf0\x9f\x98\x80 smile";  // 4-byte UTF-8
    u.birth_year = 2100;
    u.height_m = 0.5;
  })));
  auto all = store().list_users();
  ASSERT_TRUE(all);
  EXPECT_EQ(all->size(), 2u);
}

TEST_F(StoreTest, ListUsersByIdAndOwner) {
  const UserId a = add("a", 1000), b = add("b", 1001), c = add("c", 1000);
  auto all = store().list_users();
  ASSERT_TRUE(all);
  ASSERT_EQ(all->size(), 3u);
  EXPECT_EQ((*all)[0].id, a);
  EXPECT_EQ((*all)[1].id, b);
  EXPECT_EQ((*all)[2].id, c);
  auto mine = store().list_users(1000u);
  ASSERT_TRUE(mine);
  ASSERT_EQ(mine->size(), 2u);
  EXPECT_EQ((*mine)[0].display_name, "a");
  EXPECT_EQ((*mine)[1].display_name, "c");
  auto nobody = store().list_users(7u);
  ASSERT_TRUE(nobody);
  EXPECT_TRUE(nobody->empty());
}

TEST_F(StoreTest, UserIdsAreNeverReused) {
  add("first");
  const UserId last = add("last");
  auto del = store().delete_user(last);
  ASSERT_TRUE(del && *del);
  const UserId next = add("next");
  EXPECT_GT(next.value, last.value);  // AUTOINCREMENT: an old id never reaches a new person
}

// ------------------------------------------------------------------------------------------
// Scans

TEST_F(StoreTest, StoredScanRoundTripsEveryFieldAndItsFiles) {
  const UserId u = add("ana");
  const NewScan s = test::sample_stored_scan(u, 1'700'000'000'123, 3);
  const ScanFiles files = test::sample_files(3);
  auto id = store().save_scan(s, files);
  ASSERT_TRUE(id) << id.error().message;
  auto got = store().get_scan(*id);
  ASSERT_TRUE(got && got->has_value()) << (got ? "" : got.error().message);
  const Scan& g = **got;
  EXPECT_EQ(g.id, *id);
  EXPECT_EQ(static_cast<const NewScan&>(g), s);  // every field, doubles compared exactly
  ASSERT_TRUE(g.measurements);
  EXPECT_TRUE(same_bits(g.measurements->annuli, s.measurements->annuli));
  EXPECT_TRUE(same_bits(g.measurements->ab_lowest_below_chin_m, s.measurements->ab_lowest_below_chin_m));
  EXPECT_EQ(g.mesh_sha256, sha256_hex(files.mesh_ply));
  EXPECT_EQ(g.landmarks_sha256, sha256_hex(files.landmarks_json));
  EXPECT_EQ(test::read_bytes(store().file_path(g.mesh_sha256, "ply")), files.mesh_ply);
  EXPECT_EQ(test::read_bytes(store().file_path(g.landmarks_sha256, "json")), files.landmarks_json);
  EXPECT_EQ(store().file_path(g.mesh_sha256, "ply"), files_dir() / (g.mesh_sha256 + ".ply"));
  auto checked = store().verify_files();
  ASSERT_TRUE(checked) << checked.error().message;
  EXPECT_EQ(*checked, 2);
  // Scan files are private (biometric data).
  EXPECT_EQ(fs::status(store().file_path(g.mesh_sha256, "ply")).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
}

TEST_F(StoreTest, StoredScanWithoutFiles) {
  const UserId u = add("ana");
  auto id = store().save_scan(test::sample_stored_scan(u, 10), std::nullopt);
  ASSERT_TRUE(id) << id.error().message;
  auto got = store().get_scan(*id);
  ASSERT_TRUE(got && got->has_value());
  EXPECT_TRUE((*got)->measurements);
  EXPECT_TRUE((*got)->mesh_sha256.empty());
  EXPECT_TRUE((*got)->landmarks_sha256.empty());
  // Only one of the two files.
  ScanFiles mesh_only;
  mesh_only.mesh_ply = "ply only";
  auto id2 = store().save_scan(test::sample_stored_scan(u, 11), mesh_only);
  ASSERT_TRUE(id2);
  auto got2 = store().get_scan(*id2);
  ASSERT_TRUE(got2 && got2->has_value());
  EXPECT_EQ((*got2)->mesh_sha256, sha256_hex("ply only"));
  EXPECT_TRUE((*got2)->landmarks_sha256.empty());
  EXPECT_EQ(test::file_names(files_dir()), std::vector<std::string>{sha256_hex("ply only") + ".ply"});
}

TEST_F(StoreTest, AttemptsRoundTripWithOutcomeAndReason) {
  const UserId u = add("ana");
  const ScanOutcome outcomes[] = {ScanOutcome::kRefused, ScanOutcome::kCancelled, ScanOutcome::kTimeout,
                                  ScanOutcome::kSensorLost, ScanOutcome::kFailed};
  int t = 0;
  for (ScanOutcome o : outcomes) {
    NewScan s = test::sample_attempt(u, ++t, o, std::string("because ") + outcome_name(o));
    s.shape_model_sha256 = "";  // model hashes may be empty (no model loaded yet)
    auto id = store().save_scan(s, std::nullopt);
    ASSERT_TRUE(id) << id.error().message;
    auto got = store().get_scan(*id);
    ASSERT_TRUE(got && got->has_value());
    EXPECT_EQ(static_cast<const NewScan&>(**got), s) << outcome_name(o);
    EXPECT_FALSE((*got)->measurements);
  }
  // Non-finite fit values are "unknown": NULL in the database, NaN when read.
  NewScan nan_fit = test::sample_attempt(u, 100, ScanOutcome::kFailed, "fit diverged");
  nan_fit.fit_rms_m = std::numeric_limits<double>::quiet_NaN();
  nan_fit.fit_inlier_share = std::numeric_limits<double>::infinity();
  auto id = store().save_scan(nan_fit, std::nullopt);
  ASSERT_TRUE(id) << id.error().message;
  auto got = store().get_scan(*id);
  ASSERT_TRUE(got && got->has_value());
  EXPECT_TRUE(std::isnan((*got)->fit_rms_m));
  EXPECT_TRUE(std::isnan((*got)->fit_inlier_share));
  auto missing = store().get_scan(ScanId{12345});
  ASSERT_TRUE(missing);
  EXPECT_FALSE(missing->has_value());
}

TEST(ScanOutcomeNames, RoundTrip) {
  const char* names[] = {"stored", "refused", "cancelled", "timeout", "sensor_lost", "failed"};
  for (int i = 0; i < 6; ++i) {
    const auto o = static_cast<ScanOutcome>(i);
    EXPECT_STREQ(outcome_name(o), names[i]);
    EXPECT_EQ(parse_outcome(names[i]), o);
  }
  EXPECT_FALSE(parse_outcome("Stored"));
  EXPECT_FALSE(parse_outcome(""));
}

TEST_F(StoreTest, ScanValidationLeavesNothingBehind) {
  const UserId u = add("ana");
  struct Case {
    const char* what;
    NewScan s;
    bool with_files;
    ErrorCode code;
  };
  auto stored = [&](auto f) {
    NewScan s = test::sample_stored_scan(u, 5);
    f(s);
    return s;
  };
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const Case bad[] = {
      {"stored without measurements", stored([](NewScan& s) { s.measurements.reset(); }), false,
       ErrorCode::kInvalidArgument},
      {"refused with measurements", stored([](NewScan& s) { s.outcome = ScanOutcome::kRefused; }), false,
       ErrorCode::kInvalidArgument},
      {"files without measurements", test::sample_attempt(u, 5, ScanOutcome::kRefused, "r"), true,
       ErrorCode::kInvalidArgument},
      {"stored but not trusted", stored([](NewScan& s) { s.trusted = false; }), true, ErrorCode::kInvalidArgument},
      {"fused > total", stored([](NewScan& s) { s.frames_fused = 151; }), true, ErrorCode::kInvalidArgument},
      {"negative frames", stored([](NewScan& s) { s.frames_total = -1; }), true, ErrorCode::kInvalidArgument},
      {"model hash upper case", stored([](NewScan& s) { s.shape_model_sha256 = std::string(64, 'A'); }), true,
       ErrorCode::kInvalidArgument},
      {"model hash short", stored([](NewScan& s) { s.pose_model_sha256 = "abc"; }), true, ErrorCode::kInvalidArgument},
      {"NaN measurement", stored([&](NewScan& s) { s.measurements->morpho_g = nan; }), true,
       ErrorCode::kInvalidArgument},
      {"zero D_eye", stored([](NewScan& s) { s.measurements->d_eye_m = 0; }), true, ErrorCode::kInvalidArgument},
      {"geodesic method", stored([](NewScan& s) { s.measurements->geodesic_method = "heat"; }), true,
       ErrorCode::kInvalidArgument},
      {"quality_json not JSON", stored([](NewScan& s) { s.quality_json = "{\"a\":"; }), true,
       ErrorCode::kInvalidArgument},
      {"quality_json empty", stored([](NewScan& s) { s.quality_json = ""; }), true, ErrorCode::kInvalidArgument},
      {"no such user", stored([](NewScan& s) { s.user = UserId{777}; }), true, ErrorCode::kNotFound},
  };
  for (const Case& c : bad) {
    auto r = store().save_scan(c.s, c.with_files ? std::optional(test::sample_files(1)) : std::nullopt);
    ASSERT_FALSE(r) << c.what;
    EXPECT_EQ(r.error().code, c.code) << c.what << ": " << r.error().message;
    EXPECT_EQ(r.error().message.find('\n'), std::string::npos) << c.what;
  }
  EXPECT_EQ(count("SELECT count(*) FROM scans"), 0);
  EXPECT_EQ(count("SELECT count(*) FROM measurements"), 0);
  EXPECT_TRUE(test::file_names(files_dir()).empty());
}

TEST_F(StoreTest, IdenticalFilesAreStoredOnce) {
  const UserId a = add("a"), b = add("b");
  const ScanFiles files = test::sample_files(7);
  auto s1 = store().save_scan(test::sample_stored_scan(a, 1), files);
  auto s2 = store().save_scan(test::sample_stored_scan(b, 2), files);
  ASSERT_TRUE(s1 && s2);
  EXPECT_EQ(test::file_names(files_dir()).size(), 2u);  // one .ply, one .json
  auto g1 = store().get_scan(*s1), g2 = store().get_scan(*s2);
  ASSERT_TRUE(g1 && g2 && g1->has_value() && g2->has_value());
  EXPECT_EQ((*g1)->mesh_sha256, (*g2)->mesh_sha256);
  auto checked = store().verify_files();
  ASSERT_TRUE(checked);
  EXPECT_EQ(*checked, 2);  // distinct files
}

TEST_F(StoreTest, ExistingFileWithWrongContentIsReplaced) {
  const UserId a = add("a");
  const ScanFiles files = test::sample_files(8);
  const fs::path mesh = store().file_path(sha256_hex(files.mesh_ply), "ply");
  test::write_bytes(mesh, "damaged");
  auto id = store().save_scan(test::sample_stored_scan(a, 1), files);
  ASSERT_TRUE(id) << id.error().message;
  EXPECT_EQ(test::read_bytes(mesh), files.mesh_ply);
  EXPECT_TRUE(store().verify_files());
}

TEST_F(StoreTest, ListScansByTimeRangeAndOutcome) {
  const UserId u = add("ana"), other = add("bob");
  // Inserted out of time order; equal times are ordered by id.
  const std::int64_t times[] = {300, 100, 200, 200, 400};
  std::vector<ScanId> ids;
  int k = 0;
  for (std::int64_t t : times) {
    ++k;
    auto id = store().save_scan(test::sample_stored_scan(u, t, k), test::sample_files(k));
    ASSERT_TRUE(id) << id.error().message;
    ids.push_back(*id);
  }
  ASSERT_TRUE(store().save_scan(test::sample_attempt(u, 250, ScanOutcome::kRefused, "not trusted"), std::nullopt));
  ASSERT_TRUE(store().save_scan(test::sample_attempt(u, 50, ScanOutcome::kTimeout, "no head"), std::nullopt));
  ASSERT_TRUE(store().save_scan(test::sample_stored_scan(other, 200), std::nullopt));

  auto times_of = [](const std::vector<Scan>& v) {
    std::vector<std::int64_t> out;
    for (const Scan& s : v) out.push_back(s.time_ms);
    return out;
  };
  auto history = store().list_scans(u, std::numeric_limits<std::int64_t>::min(),
                                    std::numeric_limits<std::int64_t>::max(), true);
  ASSERT_TRUE(history) << history.error().message;
  EXPECT_EQ(times_of(*history), (std::vector<std::int64_t>{100, 200, 200, 300, 400}));
  EXPECT_EQ((*history)[1].id, ids[2]);
  EXPECT_EQ((*history)[2].id, ids[3]);
  for (const Scan& s : *history) EXPECT_TRUE(s.measurements && !s.mesh_sha256.empty());

  auto all = store().list_scans(u, 0, 1000, false);
  ASSERT_TRUE(all);
  EXPECT_EQ(times_of(*all), (std::vector<std::int64_t>{50, 100, 200, 200, 250, 300, 400}));
  EXPECT_EQ((*all)[0].outcome, ScanOutcome::kTimeout);
  EXPECT_EQ((*all)[0].reason, "no head");
  EXPECT_EQ((*all)[4].outcome, ScanOutcome::kRefused);

  auto window = store().list_scans(u, 200, 300, true);  // inclusive at both ends
  ASSERT_TRUE(window);
  EXPECT_EQ(times_of(*window), (std::vector<std::int64_t>{200, 200, 300}));
  auto empty = store().list_scans(u, 401, 500, false);
  ASSERT_TRUE(empty);
  EXPECT_TRUE(empty->empty());
  auto reversed = store().list_scans(u, 400, 100, false);
  ASSERT_TRUE(reversed);
  EXPECT_TRUE(reversed->empty());

  auto nobody = store().list_scans(UserId{999}, 0, 1000, false);
  ASSERT_FALSE(nobody);
  EXPECT_EQ(nobody.error().code, ErrorCode::kNotFound);
}

// ------------------------------------------------------------------------------------------
// Reference values

TEST_F(StoreTest, ReferencesRoundTripWithSiValues) {
  const UserId u = add("ana");
  struct Case {
    const char* kind;
    double value;
    const char* unit;
    double si;
  };
  const Case cases[] = {{"weight", 72.5, "kg", 72.5},      {"weight", 160, "lb", 160 * 0.45359237},
                        {"waist", 84.5, "cm", 0.845},       {"neck", 0.38, "m", 0.38},
                        {"hip", 40, "in", 40 * 0.0254},     {"height", 171, "cm", 1.71}};
  std::int64_t t = 1000;
  for (const Case& c : cases) {
    auto id = store().add_reference(u, Reference{t++, c.kind, c.value, c.unit, -1});
    ASSERT_TRUE(id) << c.kind << ": " << id.error().message;
  }
  auto refs = store().list_references(u, 0, 10'000);
  ASSERT_TRUE(refs) << refs.error().message;
  ASSERT_EQ(refs->size(), std::size(cases));
  for (std::size_t i = 0; i < refs->size(); ++i) {
    const Reference& r = (*refs)[i];
    EXPECT_EQ(r.time_ms, 1000 + static_cast<std::int64_t>(i));
    EXPECT_EQ(r.kind, cases[i].kind);
    EXPECT_EQ(r.value, cases[i].value);
    EXPECT_EQ(r.unit, cases[i].unit);
    EXPECT_DOUBLE_EQ(r.value_si, cases[i].si);
  }
  auto window = store().list_references(u, 1001, 1002);
  ASSERT_TRUE(window);
  ASSERT_EQ(window->size(), 2u);
  EXPECT_EQ((*window)[0].unit, "lb");
}

TEST_F(StoreTest, ReferenceValidation) {
  const UserId u = add("ana");
  const Reference bad[] = {
      {1, "bmi", 22, "kg", 0},          {1, "weight", 70, "cm", 0},  {1, "waist", 80, "kg", 0},
      {1, "weight", 70, "KG", 0},       {1, "weight", 5, "kg", 0},   {1, "weight", 600, "kg", 0},
      {1, "neck", 2, "m", 0},           {1, "height", 300, "cm", 0}, {1, "hip", -40, "in", 0},
      {1, "weight", std::numeric_limits<double>::quiet_NaN(), "kg", 0},
      {1, "weight", std::numeric_limits<double>::infinity(), "lb", 0},
  };
  for (const Reference& r : bad) {
    auto id = store().add_reference(u, r);
    ASSERT_FALSE(id) << r.kind << " " << r.value << " " << r.unit;
    EXPECT_EQ(id.error().code, ErrorCode::kInvalidArgument) << id.error().message;
  }
  auto nobody = store().add_reference(UserId{999}, Reference{1, "weight", 70, "kg", 0});
  ASSERT_FALSE(nobody);
  EXPECT_EQ(nobody.error().code, ErrorCode::kNotFound);
  auto list_nobody = store().list_references(UserId{999}, 0, 10);
  ASSERT_FALSE(list_nobody);
  EXPECT_EQ(list_nobody.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(count("SELECT count(*) FROM reference_values"), 0);
}

// ------------------------------------------------------------------------------------------
// Deleting a user

TEST_F(StoreTest, DeleteUserRemovesRowsAndFilesButKeepsSharedFiles) {
  const UserId gone = add("gone"), kept = add("kept");
  const ScanFiles own = test::sample_files(1), shared = test::sample_files(2);
  ASSERT_TRUE(store().save_scan(test::sample_stored_scan(gone, 1), own));
  ASSERT_TRUE(store().save_scan(test::sample_stored_scan(gone, 2), shared));
  ASSERT_TRUE(store().save_scan(test::sample_attempt(gone, 3, ScanOutcome::kCancelled, "cancel"), std::nullopt));
  ASSERT_TRUE(store().add_reference(gone, Reference{1, "weight", 70, "kg", 0}));
  ASSERT_TRUE(store().save_scan(test::sample_stored_scan(kept, 4), shared));  // same file bytes
  ASSERT_TRUE(store().add_reference(kept, Reference{1, "weight", 80, "kg", 0}));
  EXPECT_EQ(test::file_names(files_dir()).size(), 4u);

  auto deleted = store().delete_user(gone);
  ASSERT_TRUE(deleted) << deleted.error().message;
  EXPECT_TRUE(*deleted);
  auto g = store().get_user(gone);
  ASSERT_TRUE(g);
  EXPECT_FALSE(g->has_value());
  const std::string id = std::to_string(gone.value);
  EXPECT_EQ(count("SELECT count(*) FROM scans WHERE user_id = " + id), 0);
  EXPECT_EQ(count("SELECT count(*) FROM reference_values WHERE user_id = " + id), 0);
  EXPECT_EQ(count("SELECT count(*) FROM measurements"), 1);  // kept's
  EXPECT_EQ(count("SELECT count(*) FROM scans"), 1);
  EXPECT_EQ(count("SELECT count(*) FROM reference_values"), 1);

  // Own files gone, the shared ones kept for the other user's scan.
  const std::vector<std::string> expected = [&] {
    std::vector<std::string> v = {sha256_hex(shared.mesh_ply) + ".ply", sha256_hex(shared.landmarks_json) + ".json"};
    std::sort(v.begin(), v.end());
    return v;
  }();
  EXPECT_EQ(test::file_names(files_dir()), expected);
  auto checked = store().verify_files();
  ASSERT_TRUE(checked) << checked.error().message;
  EXPECT_EQ(*checked, 2);

  auto again = store().delete_user(gone);
  ASSERT_TRUE(again);
  EXPECT_FALSE(*again);
  auto refs = store().list_references(kept, 0, 10);
  ASSERT_TRUE(refs);
  EXPECT_EQ(refs->size(), 1u);
}

TEST_F(StoreTest, VerifyFilesDetectsModifiedAndMissingFiles) {
  const UserId u = add("ana");
  auto id = store().save_scan(test::sample_stored_scan(u, 1), test::sample_files(1));
  ASSERT_TRUE(id);
  auto scan = store().get_scan(*id);
  ASSERT_TRUE(scan && scan->has_value());
  const fs::path mesh = store().file_path((*scan)->mesh_sha256, "ply");
  const fs::path landmarks = store().file_path((*scan)->landmarks_sha256, "json");
  ASSERT_TRUE(store().verify_files());

  const std::string original = test::read_bytes(mesh);
  std::string modified = original;
  modified[modified.size() / 2] ^= 0x01;  // one bit
  test::write_bytes(mesh, modified);
  auto bad = store().verify_files();
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(bad.error().message.find(mesh.filename().string()), std::string::npos) << bad.error().message;

  test::write_bytes(mesh, original);
  ASSERT_TRUE(store().verify_files());
  fs::remove(landmarks);
  auto missing = store().verify_files();
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kCorrupt);
  EXPECT_NE(missing.error().message.find("missing"), std::string::npos) << missing.error().message;
  EXPECT_NE(missing.error().message.find(landmarks.filename().string()), std::string::npos);
}

TEST_F(StoreTest, MovedStoreKeepsWorking) {
  const UserId u = add("ana");
  MeasurementStore moved = std::move(*store_);
  store_.reset();
  auto got = moved.get_user(u);
  ASSERT_TRUE(got && got->has_value());
  MeasurementStore assigned = std::move(moved);
  EXPECT_TRUE(assigned.add_user(test::sample_user("bob")));
  EXPECT_EQ(assigned.schema_version(), latest_schema_version());
}

}  // namespace
}  // namespace fm::storage
