// Limit flags (limits.h).
#include "heed/cli/limits.h"

#include <fmt/format.h>

#include <cstdint>

namespace heed::cli {

namespace {

constexpr uint64_t kMiB = uint64_t{1} << 20;

// "--name N" in MiB into *bytes; the default shown is the field's value.
void AddMib(CLI::App* cmd, const std::string& name, uint64_t* bytes, uint64_t least_mib,
            uint64_t most_mib, const std::string& what) {
  cmd->add_option_function<uint64_t>(
         name, [bytes](const uint64_t& mib) { *bytes = mib * kMiB; }, what)
      ->type_name("MIB")
      ->check(CLI::Range(least_mib, most_mib))
      ->default_str(std::to_string(*bytes / kMiB));
}

}  // namespace

void AddRecordingLimitFlags(CLI::App* cmd, RecordingLimits* limits) {
  AddMib(cmd, "--max-chunk-mib", &limits->mcap.max_held_chunk_bytes, 1, uint64_t{1} << 20,
         "MCAP: most chunk bytes held at once (chunks overlapping in time, chunks out of time "
         "order held whole); over it the recording is refused");
  cmd->add_option_function<uint64_t>(
         "--max-record-mib",
         [limits](const uint64_t& mib) {
           limits->mcap.max_record_bytes = mib * kMiB;
           limits->bag.max_record_bytes = mib * kMiB;
         },
         "Bag and MCAP: largest record (a longer length field is an error, not an allocation)")
      ->type_name("MIB")
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 20))
      ->default_str(std::to_string(limits->mcap.max_record_bytes / kMiB));
  cmd->add_option("--max-message-elements", limits->decode.max_elements,
                  "Most elements one message decodes into (fields and array elements, empty "
                  "messages included)")
      ->type_name("N")
      ->check(CLI::Range(uint64_t{1}, uint64_t{1} << 40))
      ->capture_default_str();
}

void AddAllowedHostFlag(CLI::App* cmd, std::vector<std::string>* allowed_hosts) {
  cmd->add_option("--allowed-host", *allowed_hosts,
                  "With --serve: a Host name the dashboard also answers to (repeatable; IP "
                  "literals, the --serve host and localhost on loopback always are)")
      ->type_name("NAME")
      ->take_all()
      ->allow_extra_args(false);
}

}  // namespace heed::cli
