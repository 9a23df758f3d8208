// The hook of head.images (heed/ingest/image_head.h): the factory the vision plugin installs.
#include "heed/ingest/image_head.h"

namespace heed::ingest {

namespace {
ImageHeadFactory g_image_head_factory = nullptr;
}  // namespace

void SetImageHeadFactory(ImageHeadFactory factory) { g_image_head_factory = factory; }
ImageHeadFactory GetImageHeadFactory() { return g_image_head_factory; }

}  // namespace heed::ingest
