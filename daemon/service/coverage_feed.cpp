#include "daemon/service/coverage_feed.hpp"

namespace coverd::daemon {

void NoCameraFeed::start(FeedEvents events) {
  if (configured_ && events.on_link) events.on_link(false, why_);
}

void NoCameraFeed::end_run(std::string, EndDone done) {
  if (done) done(std::make_error_code(std::errc::no_such_device), why_, std::nullopt);
}

void NoCameraFeed::capture_reference(Done done) {
  done(std::make_error_code(std::errc::no_such_device), why_);
}

void NoCameraFeed::map_png(std::size_t, PngDone done) {
  done(std::make_error_code(std::errc::no_such_device), why_, {}, 1);
}

}  // namespace coverd::daemon
