// The database schema as numbered migrations (STYLE G13). Internal to storage/ (and its tests,
// which build databases at every earlier version from these same strings).
#pragma once

#include <span>

namespace fm::storage {

struct Migration {
  int version;      // PRAGMA user_version after this step; migrations()[i].version == i + 1
  const char* sql;  // one or more statements, run inside one transaction
};

// Every migration in order; the last one's version is latest_schema_version().
// Rules for adding one: append, never edit a released step; a step runs with foreign_keys=ON
// inside BEGIN IMMEDIATE, so a step that rebuilds a table must not drop a parent table
// (create the new table, copy, drop, rename only child-free tables, or add columns instead).
std::span<const Migration> migrations() noexcept;

}  // namespace fm::storage
