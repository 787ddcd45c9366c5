#include "storage/migrations.h"

#include <array>

namespace fm::storage {
namespace {

// Conventions: STRICT tables (SQLite >= 3.37: a value of the wrong type is an error, not a
// silent conversion); AUTOINCREMENT keys, so that the id of a deleted user or scan is never
// given to a new one (a client holding an old id must not reach another person's data); times
// are unix milliseconds; lengths metres; hashes 64 lower-case hex digits. The CHECKs repeat
// the store's validation, as a backstop for a bug or a hand-edited database.

// Version 1: users, scan attempts, the measurements of stored scans.
constexpr const char* kV1 = R"sql(
CREATE TABLE users (
  id           INTEGER PRIMARY KEY AUTOINCREMENT,
  display_name TEXT    NOT NULL UNIQUE CHECK (length(CAST(display_name AS BLOB)) BETWEEN 1 AND 64),
  owner_uid    INTEGER NOT NULL CHECK (owner_uid BETWEEN 0 AND 4294967295),
  created_ms   INTEGER NOT NULL,
  sex          TEXT    CHECK (sex IN ('f', 'm')),
  birth_year   INTEGER CHECK (birth_year BETWEEN 1900 AND 2100),
  height_m     REAL    CHECK (height_m BETWEEN 0.5 AND 2.5)
) STRICT;

CREATE TABLE scans (
  id                 INTEGER PRIMARY KEY AUTOINCREMENT,
  user_id            INTEGER NOT NULL REFERENCES users (id) ON DELETE CASCADE,
  time_ms            INTEGER NOT NULL,
  sensor_model       TEXT    NOT NULL,
  sensor_serial      TEXT    NOT NULL,
  software_version   TEXT    NOT NULL,
  shape_model_sha256 TEXT    NOT NULL CHECK (shape_model_sha256 = '' OR
                             (length(shape_model_sha256) = 64 AND shape_model_sha256 NOT GLOB '*[^0-9a-f]*')),
  pose_model_sha256  TEXT    NOT NULL CHECK (pose_model_sha256 = '' OR
                             (length(pose_model_sha256) = 64 AND pose_model_sha256 NOT GLOB '*[^0-9a-f]*')),
  frames_total       INTEGER NOT NULL CHECK (frames_total >= 0),
  frames_fused       INTEGER NOT NULL CHECK (frames_fused BETWEEN 0 AND frames_total),
  fit_rms_m          REAL,  -- NULL: unknown (the pipeline gave a non-finite value)
  fit_inlier_share   REAL,
  trusted            INTEGER NOT NULL CHECK (trusted IN (0, 1)),
  outcome            TEXT    NOT NULL
                     CHECK (outcome IN ('stored', 'refused', 'cancelled', 'timeout', 'sensor_lost', 'failed')),
  reason             TEXT    NOT NULL,
  quality_json       TEXT    NOT NULL CHECK (json_valid(quality_json)),
  mesh_sha256        TEXT    CHECK (length(mesh_sha256) = 64 AND mesh_sha256 NOT GLOB '*[^0-9a-f]*'),
  landmarks_sha256   TEXT    CHECK (length(landmarks_sha256) = 64 AND landmarks_sha256 NOT GLOB '*[^0-9a-f]*'),
  CHECK (outcome <> 'stored' OR trusted = 1),
  CHECK (outcome = 'stored' OR (mesh_sha256 IS NULL AND landmarks_sha256 IS NULL))
) STRICT;
CREATE INDEX scans_user_time ON scans (user_id, time_ms);
CREATE INDEX scans_mesh ON scans (mesh_sha256) WHERE mesh_sha256 IS NOT NULL;
CREATE INDEX scans_landmarks ON scans (landmarks_sha256) WHERE landmarks_sha256 IS NOT NULL;

CREATE TABLE measurements (
  scan_id                INTEGER PRIMARY KEY REFERENCES scans (id) ON DELETE CASCADE,
  d_eye_m                REAL NOT NULL CHECK (d_eye_m > 0),
  morpho_e_m             REAL NOT NULL,
  morpho_g_m             REAL NOT NULL,
  annuli_m2              REAL NOT NULL,
  ab_m                   REAL NOT NULL,
  morpho_e               REAL NOT NULL,
  morpho_g               REAL NOT NULL,
  annuli                 REAL NOT NULL,
  ab                     REAL NOT NULL,
  lambda_nose            REAL NOT NULL,
  lambda_chin            REAL NOT NULL,
  ab_lowest_below_chin_m REAL NOT NULL,
  geodesic_method        TEXT NOT NULL CHECK (geodesic_method IN ('exact', 'dijkstra'))
) STRICT;
)sql";

// Version 2: reference values a user enters (weight, girths, height), with the unit as entered
// and the value in SI units. (`references` is an SQL keyword.)
constexpr const char* kV2 = R"sql(
CREATE TABLE reference_values (
  id       INTEGER PRIMARY KEY AUTOINCREMENT,
  user_id  INTEGER NOT NULL REFERENCES users (id) ON DELETE CASCADE,
  time_ms  INTEGER NOT NULL,
  kind     TEXT    NOT NULL CHECK (kind IN ('weight', 'waist', 'neck', 'hip', 'height')),
  value    REAL    NOT NULL,
  unit     TEXT    NOT NULL CHECK ((kind = 'weight' AND unit IN ('kg', 'lb')) OR
                                   (kind <> 'weight' AND unit IN ('cm', 'm', 'in'))),
  value_si REAL    NOT NULL CHECK (value_si > 0)
) STRICT;
CREATE INDEX reference_values_user_time ON reference_values (user_id, time_ms);
)sql";

constexpr std::array<Migration, 2> kMigrations = {{{1, kV1}, {2, kV2}}};

}  // namespace

std::span<const Migration> migrations() noexcept { return kMigrations; }

}  // namespace fm::storage
