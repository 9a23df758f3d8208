// heed inspect / heed ingest (docs/method.md M10), and the loading of the image head-pose stage.
#include "heed/cli/recording.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>

#include "heed/cli/cli.h"
#include "heed/cli/commands.h"
#include "heed/cli/limits.h"
#include "heed/io/output_dir.h"
#include "heed/ingest/image_head.h"
#include "heed/recording/mcap.h"
#include "heed/recording/message.h"
#include "heed/pipeline/pipeline.h"

namespace heed::cli {
namespace fs = std::filesystem;
using recording::Recording;

namespace {

std::string Seconds(int64_t ns) {
  return fmt::format("{}.{:09d}", ns / 1000000000, static_cast<int>(ns % 1000000000));
}

std::string TopicTable(const Recording& rec) {
  int64_t first = 0, last = 0;
  uint64_t total = 0;
  bool any = false;
  size_t wn = 5, wt = 4;
  for (const auto& t : rec.topics()) {
    wn = std::max(wn, t.name.size());
    wt = std::max(wt, t.type.size());
    total += t.message_count;
    if (t.message_count == 0) continue;
    if (!any || t.first_log_time_ns < first) first = t.first_log_time_ns;
    if (!any || t.last_log_time_ns > last) last = t.last_log_time_ns;
    any = true;
  }
  std::string out = fmt::format("path:     {}\n", rec.path());
  out += fmt::format("messages: {}\n", total);
  if (any) {
    out += fmt::format("start:    {}\nend:      {}\nduration: {:.3f} s\n", Seconds(first),
                       Seconds(last), static_cast<double>(last - first) * 1e-9);
  }
  out += fmt::format("topics:   {}\n", rec.topics().size());
  out += fmt::format("  {:<{}}  {:<{}}  {:>9}  {:>9}  {:<8}  {}\n", "topic", wn, "type", wt,
                     "messages", "rate_hz", "encoding", "schema");
  for (const auto& t : rec.topics()) {
    const double span = static_cast<double>(t.last_log_time_ns - t.first_log_time_ns) * 1e-9;
    const std::string rate =
        t.message_count > 1 && span > 0
            ? fmt::format("{:.2f}", static_cast<double>(t.message_count - 1) / span)
            : "-";
    // The channel's own message and schema encodings (MCAP), ros1/ros1msg for a bag.
    const size_t slash = t.encoding.find('/');
    const std::string enc = t.encoding.empty() ? "ros1" : t.encoding.substr(0, slash);
    const std::string schema = t.encoding.empty() ? "ros1msg" : t.encoding.substr(slash + 1);
    out += fmt::format("  {:<{}}  {:<{}}  {:>9}  {:>9}  {:<8}  {}\n", t.name, wn, t.type, wt,
                       t.message_count, rate, enc, schema.empty() ? "-" : schema);
  }
  // An MCAP file's attachments and metadata.
  std::error_code ec;
  std::string magic(8, '\0');
  if (std::FILE* f = fs::is_regular_file(rec.path(), ec) ? std::fopen(rec.path().c_str(), "rb")
                                                         : nullptr) {
    magic.resize(std::fread(magic.data(), 1, magic.size(), f));
    std::fclose(f);
  }
  {
    if (magic == std::string("\x89MCAP0\r\n", 8)) {
      auto extras = recording::ReadMcapExtras(rec.path());
      if (!extras) {
        out += fmt::format("warning:  attachments and metadata: {}\n", extras.status().message());
      } else {
        if (!extras->attachments.empty()) {
          out += fmt::format("attachments: {}\n", extras->attachments.size());
        }
        for (const auto& a : extras->attachments) {
          out += fmt::format("  {}  {}  {} bytes  log_time {}  create_time {}\n", a.name,
                             a.media_type, a.data_bytes, Seconds(a.log_time_ns),
                             Seconds(a.create_time_ns));
        }
        if (!extras->metadata.empty()) {
          out += fmt::format("metadata: {}\n", extras->metadata.size());
        }
        for (const auto& m : extras->metadata) {
          out += "  " + m.name;
          for (const auto& [k, v] : m.entries) out += fmt::format("  {}={}", k, v);
          out += "\n";
        }
      }
    }
  }
  for (const auto& w : rec.warnings()) out += fmt::format("warning:  {}\n", w);
  return out;
}

void AppendJsonString(std::string_view s, std::string* out) {
  out->push_back('"');
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (c == '"' || c == '\\') {
      out->push_back('\\');
      out->push_back(c);
    } else if (u < 0x20) {
      *out += fmt::format("\\u{:04x}", u);
    } else {
      out->push_back(c);
    }
  }
  out->push_back('"');
}

// Messages decoded one JSON object a line (M10).
Result<uint64_t> WriteJsonl(Recording& rec, const std::string& only_topic,
                            const std::string& path, bool quiet,
                            const recording::DecodeOptions& decode) {
  std::vector<bool> selected(rec.topics().size(), true);
  if (!only_topic.empty()) {
    const int idx = rec.FindTopic(only_topic);
    if (idx < 0) {
      return InvalidInput(
          fmt::format("{}: topic {} is not in the recording", rec.path(), only_topic));
    }
    selected.assign(rec.topics().size(), false);
    selected[static_cast<size_t>(idx)] = true;
  }
  std::vector<std::optional<recording::MessageSchema>> schemas(rec.topics().size());
  uint64_t total = 0;
  for (size_t i = 0; i < rec.topics().size(); ++i) {
    if (!selected[i]) continue;
    const auto& t = rec.topics()[i];
    total += t.message_count;
    if (!t.undecodable.empty()) return InvalidInput(rec.path() + ": " + t.undecodable);
    auto s = recording::ParseSchema(t.type, t.definition, t.format);
    if (!s) {
      return InvalidInput(fmt::format("{}: topic {}: message definition of {}: {}", rec.path(),
                                      t.name, t.type, s.status().message()));
    }
    schemas[i] = std::move(*s);
  }
  // A file, renamed into place at the end; "-", a FIFO or a device: streamed (io::OutputStream).
  auto file = io::OutputStream::Open(path);
  if (!file) return file.status();
  auto progress = ProgressPrinter(quiet, "inspect", "messages");
  std::vector<uint64_t> index(rec.topics().size(), 0);
  std::string line;
  uint64_t done = 0;
  auto read = rec.Read(selected, [&](const recording::RawMessage& m) -> Status {
    const auto& schema = *schemas[m.topic];
    const auto& info = rec.topics()[m.topic];
    auto v = recording::Decode(schema, m.data, decode);
    if (!v) {
      return InvalidInput(fmt::format("{}: topic {} message {}: {}", rec.path(), info.name,
                                      index[m.topic], v.status().message()));
    }
    ++index[m.topic];
    const int64_t ns = m.log_time_ns;
    const double t = recording::MessageTime(schema, *v, ns);
    line.clear();
    line += "{\"topic\":";
    AppendJsonString(info.name, &line);
    line += fmt::format(",\"log_time_ns\":{},\"t\":{},\"msg\":", ns, t);
    recording::AppendJson(*v, schema.format, &line);
    line += "}\n";
    HEED_RETURN_IF_ERROR((*file)->Write(line));
    if (progress) progress(++done, total);
    return Status::Ok();
  });
  if (!read) return read.status();
  HEED_RETURN_IF_ERROR((*file)->Commit());
  return read->messages;
}

}  // namespace

Status InstallImageHeadIfNeeded(const ingest::TopicMap& map) {
  if (map.head.images.empty() || ingest::GetImageHeadFactory() != nullptr) return {};
  return LoadImageHeadPlugin();
}

void RegisterInspect(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::string recording, topic, jsonl;
    bool quiet = false;
    RecordingLimits limits;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "inspect",
      "List a recording's topics, types, message counts and time span (a ROS 1 bag, an MCAP file\n"
      "or a rosbag2 folder); with --jsonl every message decoded, one JSON object a line.");
  sub->add_option("recording", args->recording, "The recording")->required();
  sub->add_option("--topic", args->topic, "Only this topic (with --jsonl)");
  sub->add_option("--jsonl", args->jsonl,
                  "Write the messages as JSON lines {topic, log_time_ns, t, msg} (- : stdout)");
  sub->add_flag("-q,--quiet", args->quiet, "No progress");
  AddRecordingLimitFlags(sub, &args->limits);
  ctx.runs.emplace_back(sub, [args]() {
    io::InputFiles inputs;
    inputs.Add(args->recording, true);
    if (const Status st = inputs.CheckOutput(args->jsonl, "--jsonl"); !st.ok()) {
      return ReportError(st);
    }
    auto rec = recording::OpenRecording(args->recording, args->limits.mcap, args->limits.bag);
    if (!rec) return ReportError(rec.status());
    if (!args->topic.empty() && args->jsonl.empty() && (*rec)->FindTopic(args->topic) < 0) {
      return ReportError(InvalidInput(fmt::format("{}: topic {} is not in the recording",
                                                  args->recording, args->topic)));
    }
    if (args->jsonl.empty()) {
      fmt::print("{}", TopicTable(**rec));
      return 0;
    }
    auto n = WriteJsonl(**rec, args->topic, args->jsonl, args->quiet, args->limits.decode);
    if (!n) return ReportError(n.status());
    if (!args->quiet) {
      fmt::print(SummaryStream({args->jsonl}), "wrote {} message(s) to {}\n", *n, args->jsonl);
    }
    return 0;
  });
}

void RegisterIngest(CLI::App& app, CommandContext& ctx) {
  struct Args {
    std::vector<std::string> recordings;
    std::string topics, out;
    bool quiet = false;
    RecordingLimits limits;
  };
  auto args = std::make_shared<Args>();
  CLI::App* sub = app.add_subcommand(
      "ingest",
      "Turn recordings into drive folders (docs/method.md M2) with a topic map (M10): one "
      "recording\n"
      "-> OUT is the drive folder; several -> OUT/<drive>/ each. All or nothing.");
  sub->add_option("recordings", args->recordings, "Recordings (.bag, .mcap, rosbag2 folders)")
      ->required();
  sub->add_option("--topics", args->topics, "Topic map YAML (which topic plays which role)")
      ->required();
  sub->add_option("--out", args->out, "Drive folder to write (or parent folder)")->required();
  sub->add_flag("-q,--quiet", args->quiet, "No progress or summary");
  AddRecordingLimitFlags(sub, &args->limits);
  ctx.runs.emplace_back(sub, [args]() {
    // No input among what OUT replaces: checked before the reading and again at the swap.
    io::StagedDir out(args->out);
    io::InputFiles inputs;
    for (const std::string& r : args->recordings) inputs.Add(r, true);
    inputs.Add(args->topics);
    out.Protect(std::move(inputs));
    if (const Status st = out.CheckInputs(); !st.ok()) return ReportError(st);
    if (!out.symlink_target().empty() && !args->quiet) {
      fmt::print(stderr, "heed ingest: --out {} is a symlink: writing to {}\n", args->out,
                 out.symlink_target());
    }
    pipeline::InputOptions input_options;
    input_options.topics_path = args->topics;
    input_options.progress = !args->quiet;
    input_options.command = "ingest";
    input_options.require_topics = true;
    input_options.mcap = args->limits.mcap;
    input_options.bag = args->limits.bag;
    auto study = pipeline::ReadStudyInputs(input_options, args->recordings);
    if (!study) return ReportError(study.status());
    if (const Status st = InstallImageHeadIfNeeded(*study->topics); !st.ok()) {
      return ReportError(st);
    }
    auto ingest = pipeline::IngestRecordings(args->recordings, *study);
    if (!ingest) return ReportError(ingest.status());
    const auto& drives = ingest->drives;
    // OUT staged as a whole, then moved into place in one step (io::StagedDir): nothing
    // half-written on failure or kill, the drives appear (or replace a previous ingest's) all
    // together. Beside files of its own in OUT (other drives, the recordings), each drive
    // folder is swapped in one step. One recording: OUT is its drive folder (`out` above).
    for (size_t i = 0; i < drives.size(); ++i) {
      for (const auto& [name, content] : pipeline::IngestFiles(*ingest, i)) {
        if (const Status st = out.Add(name, content); !st.ok()) return ReportError(st);
      }
    }
    if (const Status st = out.Commit(); !st.ok()) return ReportError(st);
    if (!args->quiet) {
      for (const auto& d : drives) {
        for (const auto& w : d.warnings) fmt::print(stderr, "warning: {}\n", w);
        fmt::print("{}: {} messages -> drive '{}': {} head, {} objects, {} ego rows\n",
                   d.drive.source, d.messages, d.drive.meta.drive, d.drive.head.size(),
                   d.drive.objects.size(), d.drive.ego.size());
      }
      fmt::print("wrote {}\n", args->out);
    }
    return 0;
  });
}

}  // namespace heed::cli
