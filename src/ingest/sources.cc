#include "src/ingest/sources.h"

#include <fmt/format.h>

#include <algorithm>

namespace heed::ingest::internal {

using recording::FieldReader;
using recording::RawMessage;
using recording::TopicInfo;
using recording::WireFormat;

std::string Sources::Where(const Source& s) const {
  return fmt::format("{}: topic {} ({}, {})", rec_.path(), s.topic_name, s.role, s.type);
}

std::string Sources::WhereMessage(const Source& s) const {
  return fmt::format("{}: topic {} message {}", rec_.path(), s.topic_name, s.index);
}

Result<std::unique_ptr<Source>> Sources::Open(const std::string& role, const std::string& topic,
                                              const std::vector<std::string>& types,
                                              bool optional) const {
  const int idx = rec_.FindTopic(topic);
  if (idx < 0) {
    if (optional) return std::unique_ptr<Source>();
    std::string list;
    for (const auto& t : rec_.topics()) list += (list.empty() ? "" : ", ") + t.name;
    return InvalidInput(fmt::format("{}: topic {} ({}) is not in the recording (topics: {})",
                                    rec_.path(), topic, role, list.empty() ? "none" : list));
  }
  const TopicInfo& info = rec_.topics()[static_cast<size_t>(idx)];
  if (!info.undecodable.empty()) return InvalidInput(rec_.path() + ": " + info.undecodable);
  auto s = std::make_unique<Source>();
  s->role = role;
  s->topic = idx;
  s->topic_name = topic;
  s->type = BaseType(info.type);
  if (!types.empty() && std::find(types.begin(), types.end(), s->type) == types.end()) {
    std::string list;
    for (const auto& t : types) list += (list.empty() ? "" : " or ") + t;
    return InvalidInput(
        fmt::format("{}: topic {} ({}): type {} cannot play this role (expected {})", rec_.path(),
                    topic, role, info.type, list));
  }
  auto schema = recording::ParseSchema(info.type, info.definition, info.format);
  if (!schema) {
    return InvalidInput(fmt::format("{}: topic {} ({}): message definition of {}: {}", rec_.path(),
                                    topic, role, info.type, schema.status().message()));
  }
  s->schema = std::move(*schema);
  return s;
}

Status Sources::Compile(Source* s, std::vector<std::string> paths, const std::string& array,
                        const std::vector<std::string>& element_paths,
                        const std::string& map_key) const {
  std::vector<std::string> time;
  if (s->schema.root().has_header) {
    time = {"header.stamp.sec",
            s->schema.format == WireFormat::kRos1 ? "header.stamp.nsec" : "header.stamp.nanosec"};
  }
  s->time_slots = static_cast<int>(time.size());
  FieldReader::Spec spec;
  spec.paths = time;
  spec.paths.insert(spec.paths.end(), paths.begin(), paths.end());
  spec.array_path = array;
  spec.element_paths = element_paths;
  auto r = FieldReader::Compile(s->schema, spec);
  if (!r) {
    return InvalidInput(fmt::format("{}{}: {}", Where(*s),
                                    map_key.empty() ? "" : " (topic map key " + map_key + ")",
                                    r.status().message()));
  }
  s->reader = std::move(*r);
  return Status::Ok();
}

Status Sources::CompileTf(Source* s) const {
  std::vector<std::string> el = {"header.stamp.sec", s->schema.format == WireFormat::kRos1
                                                         ? "header.stamp.nsec"
                                                         : "header.stamp.nanosec"};
  for (const char* p :
       {"header.frame_id", "child_frame_id", "transform.translation.x", "transform.translation.y",
        "transform.translation.z", "transform.rotation.x", "transform.rotation.y",
        "transform.rotation.z", "transform.rotation.w"}) {
    el.push_back(p);
  }
  return Compile(s, {}, "transforms", el);
}

Status Sources::CheckTime(Source* s, double t, bool strictly) const {
  if (s->have_last) {
    if (t < s->last_t) {
      return InvalidInput(
          fmt::format("{}: time goes backwards ({:.6f} after {:.6f}); messages "
                      "must be in time order",
                      WhereMessage(*s), t, s->last_t));
    }
    if (strictly && t == s->last_t) {
      return InvalidInput(fmt::format("{}: duplicate time {:.6f}", WhereMessage(*s), t));
    }
  }
  s->last_t = t;
  s->have_last = true;
  return Status::Ok();
}

void Sources::Add(std::unique_ptr<Source> s, Handler h) {
  sources_.push_back(std::move(s));
  handlers_.push_back(std::move(h));
}

bool Sources::HasRole(const std::string& role) const {
  return std::any_of(sources_.begin(), sources_.end(),
                     [&](const auto& s) { return s->role == role; });
}

Result<uint64_t> Sources::ReadAll(const std::string& map_path,
                                  const std::function<void(size_t, size_t)>& progress) {
  // Dispatch table by topic index. A topic can feed one role only once.
  std::vector<int> by_topic(rec_.topics().size(), -1);
  std::vector<bool> selected(rec_.topics().size(), false);
  uint64_t total = 0;
  for (size_t i = 0; i < sources_.size(); ++i) {
    const size_t t = static_cast<size_t>(sources_[i]->topic);
    if (by_topic[t] >= 0) {
      return InvalidInput(
          fmt::format("{}: topic {} plays two roles ({} and {})", map_path, sources_[i]->topic_name,
                      sources_[static_cast<size_t>(by_topic[t])]->role, sources_[i]->role));
    }
    by_topic[t] = static_cast<int>(i);
    selected[t] = true;
    total += rec_.topics()[t].message_count;
  }
  size_t done = 0;
  const size_t step = std::max<size_t>(1, static_cast<size_t>(total / 100));
  auto read = rec_.Read(selected, [&](const RawMessage& m) -> Status {
    const int si = m.topic < by_topic.size() ? by_topic[m.topic] : -1;
    if (si < 0) return Status::Ok();
    Source* s = sources_[static_cast<size_t>(si)].get();
    if (!s->whole) {
      const Status st = s->reader.Read(m.data, &s->out);
      if (!st.ok()) return InvalidInput(fmt::format("{}: {}", WhereMessage(*s), st.message()));
    }
    HEED_RETURN_IF_ERROR(handlers_[static_cast<size_t>(si)](s, m));
    ++s->index;
    if (progress && ++done % step == 0) progress(done, total);
    return Status::Ok();
  });
  if (!read) return read.status();
  if (progress) progress(total, total);
  return read->messages;
}

void ReadTfMessage(const Source& s, const RawMessage& m, TransformBuffer* buffer,
                   const std::function<void(const std::string& child, double t)>& on_edge) {
  const auto& o = s.out;
  const size_t w = s.reader.spec().element_paths.size();
  for (size_t i = 0; i < o.elements; ++i) {
    const double* v = &o.element_values[i * w];
    const std::string_view* str = &o.element_strings[i * w];
    const size_t k = 2;
    double t = SecNsec(v[0], v[1]);
    if (!std::isfinite(t) || t == 0.0) t = LogTime(m.log_time_ns);
    const std::string parent = StripSlash(str[k]);
    const std::string child = StripSlash(str[k + 1]);
    Transform tf;
    tf.tx = v[k + 2];
    tf.ty = v[k + 3];
    tf.tz = v[k + 4];
    tf.q = {v[k + 5], v[k + 6], v[k + 7], v[k + 8]};
    const double n =
        std::sqrt(tf.q.x * tf.q.x + tf.q.y * tf.q.y + tf.q.z * tf.q.z + tf.q.w * tf.q.w);
    if (!std::isfinite(n) || n < 1e-9 || !std::isfinite(tf.tx) || !std::isfinite(tf.ty) ||
        !std::isfinite(tf.tz)) {
      continue;
    }
    tf.q = {tf.q.x / n, tf.q.y / n, tf.q.z / n, tf.q.w / n};
    buffer->Set(parent, child, tf);
    if (on_edge) on_edge(child, t);
  }
}

}  // namespace heed::ingest::internal
