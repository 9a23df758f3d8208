#include "src/ingest/head_reader.h"

#include <fmt/format.h>

#include <string_view>

namespace heed::ingest::internal {

using recording::RawMessage;
using recording::Value;

Status HeadReader::Open() {
  const HeadRole& role = map_.head;
  if (!role.pose.empty()) {
    auto s = sources_.Open("head.pose", role.pose, HeadPoseTypes());
    if (!s) return s.status();
    HEED_RETURN_IF_ERROR(sources_.Compile(s->get(), HeadPosePaths((*s)->type)));
    sources_.Add(std::move(*s), [this](Source* x, const RawMessage& m) { return Pose(x, m); });
    return Status::Ok();
  }
  auto s = sources_.Open("head.images", role.images,
                         {"sensor_msgs/Image", "sensor_msgs/CompressedImage"});
  if (!s) return s.status();
  const ImageHeadFactory factory = GetImageHeadFactory();
  if (factory == nullptr) {
    return InvalidInput(
        fmt::format("{}: topic {} (head.images): the head-pose stage (vision "
                    "plugin) is not loaded",
                    sources_.path(), role.images));
  }
  auto est = factory(role.headpose);
  if (!est) return est.status().WithContext(map_.path + ": head.headpose");
  images_ = std::move(*est);
  (*s)->whole = true;
  sources_.Add(std::move(*s), [this](Source* x, const RawMessage& m) { return Images(x, m); });
  return Status::Ok();
}

Status HeadReader::Pose(Source* s, const RawMessage& m) {
  const double t = s->Time(m);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, t, true));
  head_.push_back(HeadFromQuat(t, {s->Value(0), s->Value(1), s->Value(2), s->Value(3)}));
  return Status::Ok();
}

Status HeadReader::Images(Source* s, const RawMessage& m) {
  auto v = recording::Decode(s->schema, m.data);
  if (!v) {
    return InvalidInput(fmt::format("{}: {}", sources_.WhereMessage(*s), v.status().message()));
  }
  ImageFrame f;
  f.t = recording::MessageTime(s->schema, *v, m.log_time_ns);
  HEED_RETURN_IF_ERROR(sources_.CheckTime(s, f.t, true));
  const Value* data = v->Field("data");
  if (data == nullptr || data->kind != Value::Kind::kPrimitiveArray) {
    return InvalidInput(
        fmt::format("{}: field 'data' is not a byte array", sources_.WhereMessage(*s)));
  }
  f.data = data->bytes;
  auto str = [&](const char* name) -> std::string_view {
    const Value* x = v->Field(name);
    return x != nullptr && x->kind == Value::Kind::kString ? x->str : std::string_view();
  };
  auto num = [&](const char* name) -> uint32_t {
    const Value* x = v->Field(name);
    return x == nullptr ? 0 : static_cast<uint32_t>(x->AsDouble().value_or(0));
  };
  if (s->type == "sensor_msgs/CompressedImage") {
    f.compressed = true;
    f.format = str("format");
  } else {
    f.encoding = str("encoding");
    f.width = num("width");
    f.height = num("height");
    f.step = num("step");
    f.big_endian = num("is_bigendian") != 0;
  }
  const Status st = images_->Push(f);
  if (!st.ok()) return InvalidInput(fmt::format("{}: {}", sources_.WhereMessage(*s), st.message()));
  return Status::Ok();
}

Status HeadReader::Finish() {
  if (!images_) return Status::Ok();
  auto h = images_->Finish();
  if (!h) return h.status().WithContext(sources_.path() + ": topic " + map_.head.images);
  head_ = std::move(*h);
  return Status::Ok();
}

}  // namespace heed::ingest::internal
