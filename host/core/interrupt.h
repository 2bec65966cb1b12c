#pragma once
// Ctrl-C, SIGTERM or SIGHUP during a long command: the process stops at once, removes the
// temporary files of writes in progress (so no partial output and no stray "*.tmp-<pid>" is left,
// and previous outputs stay as they were), prints one line and exits 128 + the signal number.
#include <filesystem>
#include <functional>

namespace polytile {

// Routes SIGINT, SIGTERM and SIGHUP to a watcher thread (blocked everywhere else, taken with
// sigwait), so the clean-up runs as ordinary code under the registry lock below rather than in a
// signal handler racing the threads that create files. Call it first thing in main, before any
// thread exists: threads inherit the blocked signals. `program` prefixes the message
// ("polytile: interrupted by SIGTERM; unfinished outputs were removed"). Idempotent.
void installInterruptHandling(const char* program);

// The registry of temporary files an interrupt must remove (used by writeFileAtomically; works
// whether or not installInterruptHandling was called). Under one lock, so an interrupt sees a
// temporary either not yet created or registered, and either not yet renamed or forgotten.
//
// Remembers `path`, then calls `create` (which creates the file there). If `create` throws,
// `path` is forgotten again and the exception propagates.
void createTemporaryFile(const std::filesystem::path& path, const std::function<void()>& create);

// Calls `finish` (which renames the file away or removes it), then forgets `path`, even when
// `finish` throws.
void finishTemporaryFile(const std::filesystem::path& path, const std::function<void()>& finish);

}  // namespace polytile
