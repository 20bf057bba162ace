#include "server/server.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include <array>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <iterator>
#include <sstream>
#include <thread>

#include "core/time.hpp"
#include "server/http_util.hpp"
#include "server/live_feed.hpp"

namespace mh::server {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using nlohmann::json;

namespace {

constexpr auto kReadTimeout = std::chrono::seconds(30);
constexpr std::size_t kHeaderLimit = 16 * 1024;
constexpr std::size_t kWsReadLimit = 4096;
// Messages a WebSocket client may have queued before it is considered dead and closed.
constexpr std::size_t kWsQueueHardLimit = 256;
constexpr std::int64_t kLogPollNs = 100'000'000;

enum class MsgKind { Reliable, Frames, Status };
constexpr std::size_t kMaxQueued[] = {kWsQueueHardLimit, 2, 1};  // per kind, besides the one in flight

std::string_view event_name(core::HubEvent::Kind k) {
  switch (k) {
    case core::HubEvent::Kind::SkeletonAppeared: return "skeleton_appeared";
    case core::HubEvent::Kind::SkeletonLost: return "skeleton_lost";
    case core::HubEvent::Kind::TrackerAdded: return "tracker_added";
    case core::HubEvent::Kind::TrackerRemoved: return "tracker_removed";
  }
  return "unknown";
}

// One frames message for every tracker with recent data: positions in hub space (mm
// resolution) and confidence, flat per skeleton: [x, y, z, c] * 21 joints.
void append_frame(std::string& out, const core::Frame& f, std::int64_t now_ns, bool& first) {
  auto it = std::back_inserter(out);
  fmt::format_to(it, "{}{{\"id\":{},\"seq\":{},\"age_ms\":{:.1f},\"skeletons\":[", first ? "" : ",", f.tracker_id,
                 f.sequence, (now_ns - f.receive_time_ns) * 1e-6);
  first = false;
  for (std::size_t s = 0; s < f.skeleton_count; ++s) {
    const auto& sk = f.skeletons[s];
    fmt::format_to(it, "{}{{\"id\":{},\"posture\":\"{}\",\"joints\":[", s ? "," : "", sk.id, core::name(sk.posture));
    for (std::size_t j = 0; j < core::kJointCount; ++j) {
      const auto& p = sk.joints[j].position;
      fmt::format_to(it, "{}{:.3f},{:.3f},{:.3f},{}", j ? "," : "", p.x(), p.y(), p.z(),
                     static_cast<int>(sk.joints[j].confidence));
    }
    out += "]}";
  }
  out += "]}";
}

// What the hub owns: forwards to the server's LiveFeed, which must outlive the hub's use
// of it (Server::stop removes this before the feed goes away).
class FeedForwarder final : public core::Output {
 public:
  explicit FeedForwarder(LiveFeed& feed) : feed_(feed) {}
  void on_frame(const core::Frame& f) override { feed_.on_frame(f); }
  void on_event(const core::HubEvent& e) override { feed_.on_event(e); }
  nlohmann::json status() const override { return feed_.status(); }

 private:
  LiveFeed& feed_;
};

}  // namespace

std::string default_web_root() {
  if (const char* env = std::getenv("MOTIONHUB_WEB_DIR"); env && *env) return env;
  return MH_WEB_DIST_DIR;
}

struct Server::Impl {
  // Declared first so it is destroyed last: pending handlers own sessions that use it.
  net::io_context ioc;
  hub::Hub& hub;
  const core::Registry& registry;
  ServerOptions options;
  PersistFn persist;
  std::shared_ptr<LogBuffer> logs;
  // Owned here so it outlives its registration in the hub (which holds a forwarder).
  std::unique_ptr<LiveFeed> feed = std::make_unique<LiveFeed>();
  std::unique_ptr<Api> api;
  std::filesystem::path web_root;  // canonical, empty if none
  bool token_required = false;
  std::uint16_t bound_port = 0;
  std::string url_host;

  tcp::acceptor acceptor{ioc};
  net::strand<net::io_context::executor_type> strand{net::make_strand(ioc)};  // broadcast, timers, persistence
  net::steady_timer feed_timer{strand}, status_timer{strand}, persist_timer{strand};
  std::vector<std::thread> threads;
  bool started = false, stopped = false;

  struct WsSession;
  std::mutex sessions_mutex;
  std::vector<std::weak_ptr<WsSession>> sessions;
  std::atomic<std::uint64_t> ws_connections{0}, ws_dropped{0}, http_requests{0}, http_rejected{0};

  // Persistence: the timer on the strand; the write itself (strand, persist_now() on an
  // HTTP thread, stop()) under persist_mutex.
  std::atomic<bool> dirty{false};
  std::mutex persist_mutex;  // persist_error and the write itself
  std::string persist_error;
  std::uint64_t persist_count = 0;

  std::uint64_t last_log_seq = 0;
  std::int64_t next_log_poll_ns = 0;

  Impl(hub::Hub& h, const core::Registry& r, ServerOptions o, PersistFn p, std::shared_ptr<LogBuffer> l)
      : ioc(std::max(1, o.threads)), hub(h), registry(r), options(std::move(o)), persist(std::move(p)), logs(std::move(l)) {}

  // --- HTTP -----------------------------------------------------------------------------

  using Request = http::request<http::string_body>;
  using Response = http::response<http::string_body>;

  static Response json_response(const Request& req, int status, const json& body) {
    Response res{static_cast<http::status>(status), req.version()};
    res.set(http::field::server, "motionhub");
    res.set(http::field::content_type, "application/json");
    res.set(http::field::cache_control, "no-store");
    res.set("X-Content-Type-Options", "nosniff");
    res.keep_alive(req.keep_alive());
    if (!body.is_null()) res.body() = body.dump(-1, ' ', false, json::error_handler_t::replace);
    res.prepare_payload();
    return res;
  }

  static Response error_response(const Request& req, int status, const std::string& message, const std::string& key = {}) {
    json b = {{"error", message}};
    if (!key.empty()) b["key"] = key;
    auto res = json_response(req, status, b);
    if (status == 401) res.set(http::field::www_authenticate, "Bearer realm=\"motionhub\"");
    return res;
  }

  // Checks the request's origin and token. Returns an error response, or nullopt if allowed.
  std::optional<Response> check_access(const Request& req, const Target& t, bool needs_auth) {
    const std::string host = host_of(std::string_view(req[http::field::host]));
    // DNS rebinding: a page from evil.example resolving to 127.0.0.1 sends its own Host.
    if (!token_required && !host.empty() && !is_loopback_host(host))
      return error_response(req, 403, "this hub only answers requests addressed to a loopback host", "host");
    // Cross-site requests (a page elsewhere posting to the hub): browsers send Origin.
    const auto origin_header = req[http::field::origin];
    if (!origin_header.empty()) {
      const std::string origin = host_of(std::string_view(origin_header));
      const bool same = origin == host || (is_loopback_host(origin) && is_loopback_host(host));
      if (!same) return error_response(req, 403, "cross-origin request refused", "origin");
    }
    if (needs_auth && token_required) {
      std::string given;
      const auto auth = std::string_view(req[http::field::authorization]);
      if (auth.rfind("Bearer ", 0) == 0) given = std::string(auth.substr(7));
      else if (auto it = t.query.find("token"); it != t.query.end()) given = it->second;
      if (given.empty() || !constant_time_equal(given, options.token))
        return error_response(req, 401, given.empty() ? "an access token is required (Authorization: Bearer TOKEN or ?token=TOKEN)"
                                                      : "wrong access token",
                              "token");
    }
    return std::nullopt;
  }

  Response handle_http(Request& req) {
    http_requests.fetch_add(1, std::memory_order_relaxed);
    auto target = parse_target(std::string_view(req.target()));
    if (!target) return error_response(req, 400, "malformed request target", "path");
    const bool is_api = target->path == "/api" || target->path.rfind("/api/", 0) == 0;
    if (auto denied = check_access(req, *target, is_api)) {
      http_rejected.fetch_add(1, std::memory_order_relaxed);
      return *denied;
    }
    if (is_api) {
      const auto method = std::string(req.method_string());
      if (!req.body().empty()) {
        const auto ct = std::string_view(req[http::field::content_type]);
        if (ct.rfind("application/json", 0) != 0)
          return error_response(req, 415, "request bodies must be JSON (Content-Type: application/json)", "content-type");
      }
      ApiRequest areq{method, target->path, target->query, std::move(req.body())};
      auto res = api->handle(areq);
      return json_response(req, res.status, res.body);
    }
    return serve_static(req, target->path);
  }

  Response serve_static(const Request& req, const std::string& path) {
    if (req.method() != http::verb::get && req.method() != http::verb::head)
      return error_response(req, 405, "static files only answer GET and HEAD");
    std::optional<std::filesystem::path> file;
    if (!web_root.empty()) file = resolve_static(web_root, path);
    if (!file) {
      if (path == "/" || path == "/index.html") {
        Response res{http::status::ok, req.version()};
        res.set(http::field::content_type, "text/html; charset=utf-8");
        res.body() =
            "<!doctype html><title>MotionHub</title><h1>MotionHub</h1><p>The web console is not built "
            "(run <code>scripts/setup_web.sh</code>). The API is at <a href=\"/api/status\">/api/status</a>.</p>";
        res.keep_alive(req.keep_alive());
        res.prepare_payload();
        return res;
      }
      return error_response(req, 404, "not found", "path");
    }
    std::ifstream in(*file, std::ios::binary);
    std::ostringstream ss;
    ss << in.rdbuf();
    Response res{http::status::ok, req.version()};
    res.set(http::field::server, "motionhub");
    res.set(http::field::content_type, mime_type(*file));
    res.set("X-Content-Type-Options", "nosniff");
    // Vite puts content hashes in asset names; the page itself must always be fresh.
    res.set(http::field::cache_control,
            file->filename() == "index.html" ? "no-cache" : "public, max-age=3600");
    if (req.method() == http::verb::get) res.body() = ss.str();
    res.keep_alive(req.keep_alive());
    res.prepare_payload();
    if (req.method() == http::verb::head) res.content_length(ss.str().size());
    return res;
  }

  class HttpSession : public std::enable_shared_from_this<HttpSession> {
   public:
    HttpSession(tcp::socket&& socket, Impl& server) : stream_(std::move(socket)), server_(server) {}
    void run() {
      net::dispatch(stream_.get_executor(), [self = shared_from_this()] { self->read(); });
    }

   private:
    void read() {
      parser_.emplace();
      parser_->body_limit(server_.options.max_body_bytes);
      parser_->header_limit(kHeaderLimit);
      stream_.expires_after(kReadTimeout);
      http::async_read(stream_, buffer_, *parser_,
                       [self = shared_from_this()](beast::error_code ec, std::size_t) { self->on_read(ec); });
    }

    void on_read(beast::error_code ec) {
      if (ec == http::error::end_of_stream) return close();
      if (ec == http::error::body_limit || ec == http::error::header_limit) {
        Request dummy;
        dummy.version(11);
        dummy.keep_alive(false);
        const bool body = ec == http::error::body_limit;
        return write(error_response(dummy, body ? 413 : 431,
                                    body ? "request body larger than " + std::to_string(server_.options.max_body_bytes) + " bytes"
                                         : "request header too large",
                                    body ? "body" : "header"),
                     true);
      }
      if (ec) return close();
      Request req = parser_->release();
      if (websocket::is_upgrade(req)) return server_.upgrade(stream_.release_socket(), std::move(req));
      auto res = server_.handle_http(req);
      write(std::move(res), !req.keep_alive());
    }

    void write(Response res, bool close_after) {
      auto sp = std::make_shared<Response>(std::move(res));
      stream_.expires_after(kReadTimeout);
      http::async_write(stream_, *sp, [self = shared_from_this(), sp, close_after](beast::error_code ec, std::size_t) {
        if (ec || close_after || sp->need_eof()) return self->close();
        self->read();
      });
    }

    // Half-closes, then reads and discards what the client still sends (e.g. the rest of
    // an oversize body) for a moment: closing with unread data would reset the connection
    // and could destroy the error response before the client has read it.
    void close() {
      beast::error_code ec;
      stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
      stream_.expires_after(std::chrono::seconds(2));
      linger();
    }
    void linger() {
      stream_.async_read_some(net::buffer(discard_), [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (!ec) self->linger();
      });
    }
    std::array<char, 4096> discard_{};

    beast::tcp_stream stream_;
    beast::flat_buffer buffer_;
    std::optional<http::request_parser<http::string_body>> parser_;
    Impl& server_;
  };

  // --- WebSocket ------------------------------------------------------------------------

  struct WsSession : public std::enable_shared_from_this<WsSession> {
    WsSession(tcp::socket&& socket, Impl& server) : ws(std::move(socket)), server(server) {}

    void run(Request req) {
      ws.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
      ws.set_option(websocket::stream_base::decorator(
          [](websocket::response_type& res) { res.set(http::field::server, "motionhub"); }));
      ws.read_message_max(kWsReadLimit);
      auto sp = std::make_shared<Request>(std::move(req));
      ws.async_accept(*sp, [self = shared_from_this(), sp](beast::error_code ec) {
        if (ec) return;
        self->server.register_session(self);
        self->read();
      });
    }

    void read() {
      ws.async_read(in, [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (ec) return self->closed.store(true);
        self->on_message(beast::buffers_to_string(self->in.data()));
        self->in.consume(self->in.size());
        self->read();
      });
    }

    // Client settings: {"type":"subscribe","rate":30,"frames":true,"logs":true}.
    void on_message(const std::string& text) {
      const json m = json::parse(text, nullptr, false);
      if (!m.is_object() || m.value("type", "") != "subscribe") {
        enqueue(std::make_shared<const std::string>(
                    json{{"type", "error"}, {"error", "expected {\"type\":\"subscribe\", \"rate\": Hz, ...}"}}.dump()),
                MsgKind::Reliable);
        return;
      }
      if (m.contains("rate") && m["rate"].is_number()) {
        const double r = m["rate"].get<double>();
        rate_hz.store(std::clamp(r, 0.0, server.options.max_feed_rate_hz));  // 0 = no frames
      }
      if (m.contains("frames") && m["frames"].is_boolean()) frames.store(m["frames"].get<bool>());
      if (m.contains("logs") && m["logs"].is_boolean()) logs.store(m["logs"].get<bool>());
      enqueue(std::make_shared<const std::string>(
                  json{{"type", "subscribed"}, {"rate", rate_hz.load()}, {"frames", frames.load()}, {"logs", logs.load()}}.dump()),
              MsgKind::Reliable);
    }

    // Any thread: queues a message on this session's strand.
    void send(std::shared_ptr<const std::string> msg, MsgKind kind) {
      if (closed.load(std::memory_order_relaxed)) return;
      net::post(ws.get_executor(), [self = shared_from_this(), msg = std::move(msg), kind] { self->enqueue(msg, kind); });
    }

    void enqueue(std::shared_ptr<const std::string> msg, MsgKind kind) {
      if (closed) return;
      // Latest wins per kind: drop the oldest queued (not in flight) message of this kind.
      std::size_t same = 0;
      for (std::size_t i = writing ? 1 : 0; i < queue.size(); ++i) same += queue[i].second == kind;
      const std::size_t limit = kMaxQueued[static_cast<int>(kind)];
      while (same >= limit && kind != MsgKind::Reliable) {
        for (std::size_t i = writing ? 1 : 0; i < queue.size(); ++i)
          if (queue[i].second == kind) {
            queue.erase(queue.begin() + static_cast<std::ptrdiff_t>(i));
            break;
          }
        --same;
        server.ws_dropped.fetch_add(1, std::memory_order_relaxed);
      }
      if (queue.size() >= kWsQueueHardLimit) {  // not reading at all: give up on it
        closed = true;
        beast::error_code ec;
        beast::get_lowest_layer(ws).socket().close(ec);
        return;
      }
      queue.emplace_back(std::move(msg), kind);
      if (!writing) write_next();
    }

    void write_next() {
      if (queue.empty() || closed) {
        writing = false;
        return;
      }
      writing = true;
      ws.text(true);
      ws.async_write(net::buffer(*queue.front().first), [self = shared_from_this()](beast::error_code ec, std::size_t) {
        if (ec) {
          self->closed = true;
          return;
        }
        self->queue.pop_front();
        self->write_next();
      });
    }

    void shutdown() {
      net::post(ws.get_executor(), [self = shared_from_this()] {
        self->closed = true;
        beast::error_code ec;
        beast::get_lowest_layer(self->ws).socket().close(ec);
      });
    }

    websocket::stream<beast::tcp_stream> ws;
    Impl& server;
    beast::flat_buffer in;
    std::deque<std::pair<std::shared_ptr<const std::string>, MsgKind>> queue;  // session strand
    bool writing = false;                                                     // session strand
    std::atomic<bool> closed{false};
    std::atomic<double> rate_hz{30};
    std::atomic<bool> frames{true}, logs{true};
    std::int64_t next_due_ns = 0;  // broadcast strand only
  };

  void upgrade(tcp::socket&& socket, Request req) {
    auto target = parse_target(std::string_view(req.target()));
    Request probe = req;  // for error responses
    auto reject = [&](Response res) {
      http_rejected.fetch_add(1, std::memory_order_relaxed);
      beast::tcp_stream stream(std::move(socket));
      res.keep_alive(false);
      beast::error_code ec;
      stream.expires_after(std::chrono::seconds(5));
      http::write(stream, res, ec);  // small, best effort; the socket is ours alone
    };
    if (!target || target->path != "/ws") return reject(error_response(probe, 404, "WebSocket endpoint is /ws", "path"));
    if (auto denied = check_access(req, *target, true)) return reject(*denied);
    auto session = std::make_shared<WsSession>(std::move(socket), *this);
    session->rate_hz.store(options.default_feed_rate_hz);
    if (auto it = target->query.find("rate"); it != target->query.end()) {
      try {
        session->rate_hz.store(std::clamp(std::stod(it->second), 0.0, options.max_feed_rate_hz));
      } catch (const std::exception&) {
      }
    }
    session->run(std::move(req));
  }

  void register_session(const std::shared_ptr<WsSession>& s) {
    ws_connections.fetch_add(1, std::memory_order_relaxed);
    {
      std::lock_guard lock(sessions_mutex);
      sessions.push_back(s);
    }
    net::post(strand, [this] { wake_feed(); });
    json hello = {{"type", "hello"}, {"status", api->status()}, {"feed", {{"rate", s->rate_hz.load()}, {"max_rate", options.max_feed_rate_hz}}}};
    if (logs) {
      json lines = json::array();
      for (const auto& l : logs->since(0)) lines.push_back(l.to_json());
      hello["logs"] = lines;
    }
    s->send(std::make_shared<const std::string>(hello.dump(-1, ' ', false, json::error_handler_t::replace)), MsgKind::Reliable);
  }

  std::vector<std::shared_ptr<WsSession>> live_sessions() {
    std::vector<std::shared_ptr<WsSession>> out;
    std::lock_guard lock(sessions_mutex);
    std::erase_if(sessions, [&](const std::weak_ptr<WsSession>& w) {
      auto s = w.lock();
      if (!s || s->closed.load()) return true;
      out.push_back(std::move(s));
      return false;
    });
    return out;
  }

  // --- Broadcast (strand) ---------------------------------------------------------------

  std::int64_t feed_period_ns() const { return static_cast<std::int64_t>(1e9 / std::max(1.0, options.max_feed_rate_hz)); }

  // The feed and status timers run only while a WebSocket client is connected: with
  // none, the server costs no wake-ups and the live feed no copies (LiveFeed::watched).
  // Strand only.
  bool feed_running = false, status_running = false;

  void wake_feed() {
    feed->set_watched(true);
    if (!feed_running) {
      feed_running = true;
      schedule_feed();
    }
    if (!status_running) {
      status_running = true;
      schedule_status();
    }
  }

  void schedule_feed() {
    feed_timer.expires_after(std::chrono::nanoseconds(feed_period_ns()));
    feed_timer.async_wait([this](beast::error_code ec) {
      if (ec) return;
      if (live_sessions().empty()) {
        feed->set_watched(false);
        core::HubEvent e;
        while (feed->pop_event(e)) {}  // for no one; a new client starts from its hello
        feed_running = false;
        return;
      }
      feed_tick();
      schedule_feed();
    });
  }

  void feed_tick() {
    const std::int64_t now = core::now_ns();
    auto all = live_sessions();
    // Events first, so a "skeleton_lost" is seen before the frames without it.
    json events = json::array();
    core::HubEvent e;
    while (feed->pop_event(e))
      events.push_back({{"kind", event_name(e.kind)}, {"tracker", e.tracker_id}, {"skeleton", e.skeleton_id}});
    if (!events.empty() && !all.empty()) {
      auto msg = std::make_shared<const std::string>(json{{"type", "events"}, {"events", events}}.dump());
      for (auto& s : all) s->send(msg, MsgKind::Reliable);
    }
    if (logs && now >= next_log_poll_ns) {
      next_log_poll_ns = now + kLogPollNs;
      if (logs->last_seq() > last_log_seq) {
        json lines = json::array();
        for (const auto& l : logs->since(last_log_seq)) {
          lines.push_back(l.to_json());
          last_log_seq = l.seq;
        }
        auto msg = std::make_shared<const std::string>(
            json{{"type", "log"}, {"lines", lines}}.dump(-1, ' ', false, json::error_handler_t::replace));
        for (auto& s : all)
          if (s->logs.load()) s->send(msg, MsgKind::Reliable);
      }
    }
    std::shared_ptr<const std::string> frames;
    for (auto& s : all) {
      const double rate = s->rate_hz.load();
      if (!s->frames.load() || rate <= 0 || now < s->next_due_ns) continue;
      const auto period = static_cast<std::int64_t>(1e9 / rate);
      // Keep the cadence without bursts after a stall.
      s->next_due_ns = std::max(s->next_due_ns + period, now - period / 2);
      if (!frames) frames = serialize_frames(now);
      s->send(frames, MsgKind::Frames);
    }
  }

  std::shared_ptr<const std::string> serialize_frames(std::int64_t now) {
    std::string out;
    out.reserve(4096);
    fmt::format_to(std::back_inserter(out), "{{\"type\":\"frames\",\"time\":{:.4f},\"trackers\":[", now * 1e-9);
    bool first = true;
    feed->for_each_latest(now, core::seconds_to_ns(options.frame_max_age_s),
                          [&](const core::Frame& f) { append_frame(out, f, now, first); });
    out += "]}";
    return std::make_shared<const std::string>(std::move(out));
  }

  void schedule_status() {
    status_timer.expires_after(std::chrono::milliseconds(static_cast<int>(options.status_interval_s * 1000)));
    status_timer.async_wait([this](beast::error_code ec) {
      if (ec) return;
      auto all = live_sessions();
      if (all.empty()) {
        status_running = false;
        return;
      }
      {
        auto msg = std::make_shared<const std::string>(
            json{{"type", "status"}, {"status", api->status()}}.dump(-1, ' ', false, json::error_handler_t::replace));
        for (auto& s : all) s->send(msg, MsgKind::Status);
        push_calibration_progress(all);
      }
      schedule_status();
    });
  }

  // Calibration progress as an event while a calibration collects, and once more when it
  // ends (with its result), through the capability's own GET: the same answer as
  // GET /api/calibration. Status strand only.
  void push_calibration_progress(const std::vector<std::shared_ptr<WsSession>>& all) {
    if (!api->has_capability("calibration")) return;
    ApiResponse res;
    try {
      res = api->handle(ApiRequest{"GET", "/api/calibration", {}, ""});
    } catch (const std::exception&) {
      return;
    }
    const bool collecting = res.status == 200 && res.body.value("collecting", false);
    if (!collecting && !calibration_was_collecting) return;
    calibration_was_collecting = collecting;
    if (res.status != 200) return;  // cancelled meanwhile: nothing more to report
    auto msg = std::make_shared<const std::string>(
        json{{"type", "calibration"}, {"calibration", res.body}}.dump(-1, ' ', false, json::error_handler_t::replace));
    for (auto& s : all) s->send(msg, MsgKind::Reliable);
  }
  bool calibration_was_collecting = false;  // status strand only

  json server_info() {
    std::lock_guard lock(persist_mutex);
    return {{"clients", live_sessions().size()},
            {"ws_connections", ws_connections.load()},
            {"ws_frames_dropped", ws_dropped.load()},
            {"http_requests", http_requests.load()},
            {"http_rejected", http_rejected.load()},
            {"token_required", token_required},
            {"persisted", persist_count},
            {"persist_error", persist_error},
            {"persist_enabled", static_cast<bool>(persist)}};
  }

  // Any thread (after an API change): writes the state after a quiet period.
  void on_change() {
    if (!persist) return;
    dirty = true;
    net::post(strand, [this] {
      persist_timer.expires_after(std::chrono::milliseconds(static_cast<int>(options.persist_delay_s * 1000)));
      persist_timer.async_wait([this](beast::error_code ec) {
        if (!ec) write_state();
      });
    });
  }

  // Any thread: writes a change now (not after the quiet period) and reports the outcome.
  json persist_now() {
    if (!persist) return {{"persisted", false}, {"persist_error", "this server does not persist changes"}};
    dirty = true;
    write_state();
    std::lock_guard lock(persist_mutex);
    return {{"persisted", persist_error.empty()}, {"persist_error", persist_error}};
  }

  void write_state() {
    if (!persist || !dirty.exchange(false)) return;
    std::lock_guard lock(persist_mutex);
    try {
      persist(api->persisted_state());
      ++persist_count;
      persist_error.clear();
    } catch (const std::exception& e) {
      persist_error = e.what();
      spdlog::error("control server: could not save the configuration: {}", e.what());
    }
  }

  void accept() {
    acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
      if (ec == net::error::operation_aborted || !acceptor.is_open()) return;
      if (!ec) std::make_shared<HttpSession>(std::move(socket), *this)->run();
      accept();
    });
  }
};

Server::Server(hub::Hub& hub, const core::Registry& registry, ServerOptions options, PersistFn persist,
               std::shared_ptr<LogBuffer> logs)
    : impl_(std::make_unique<Impl>(hub, registry, std::move(options), std::move(persist), std::move(logs))) {
  impl_->api = std::make_unique<Api>(hub, registry, impl_->feed.get(), [this] { impl_->on_change(); });
}

Server::~Server() { stop(); }

void Server::set_capability(const std::string& name, CapabilityHandler handler) {
  impl_->api->set_capability(name, std::move(handler));
}

Api& Server::api() { return *impl_->api; }

void Server::start() {
  auto& d = *impl_;
  if (d.started) return;
  beast::error_code ec;
  std::string host = d.options.host == "localhost" ? "127.0.0.1" : d.options.host;
  const auto address = net::ip::make_address(host, ec);
  if (ec) throw core::ConfigError("http", "'" + d.options.host + "' is not an IP address (use e.g. 127.0.0.1 or 0.0.0.0)");
  d.token_required = d.options.require_token || !address.is_loopback();
  if (d.token_required && d.options.token.empty()) d.options.token = generate_token();
  if (!d.token_required) d.options.token.clear();

  if (!d.options.web_root.empty()) {
    std::error_code fec;
    auto root = std::filesystem::canonical(d.options.web_root, fec);
    if (!fec && std::filesystem::is_directory(root)) d.web_root = root;
    else spdlog::warn("control server: web UI folder {} not found (run scripts/setup_web.sh); serving the API only",
                      d.options.web_root);
  }

  const tcp::endpoint endpoint(address, d.options.port);
  d.acceptor.open(endpoint.protocol(), ec);
  if (!ec) d.acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) d.acceptor.bind(endpoint, ec);
  if (!ec) d.acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) {
    beast::error_code ignore;
    d.acceptor.close(ignore);
    throw core::ConfigError("http", "cannot listen on " + d.options.host + ":" + std::to_string(d.options.port) + ": " + ec.message());
  }
  d.bound_port = d.acceptor.local_endpoint().port();
  d.url_host = address.is_v6() ? "[" + address.to_string() + "]" : address.to_string();
  if (address.is_unspecified()) d.url_host = address.is_v6() ? "[::1]" : "127.0.0.1";

  d.api->set_server_info([this] { return impl_->server_info(); });
  d.api->set_persist_now([this] { return impl_->persist_now(); });
  d.hub.add_output(hub::OutputConfig{kLiveFeedType, "control server live feed", json::object()},
                   std::make_unique<FeedForwarder>(*d.feed));

  d.started = true;
  d.accept();
  // The feed's timers start with the first WebSocket client (wake_feed).
  net::post(d.strand, [&d] {
    if (d.live_sessions().empty()) d.feed->set_watched(false);
  });
  for (int i = 0; i < std::max(1, d.options.threads); ++i) d.threads.emplace_back([&d] { d.ioc.run(); });
  spdlog::info("control server on {}{}", url(), d.web_root.empty() ? " (API only: web UI not built)" : "");
}

void Server::stop() {
  auto& d = *impl_;
  if (!d.started || d.stopped) return;
  d.stopped = true;
  net::post(d.strand, [&d] {
    beast::error_code ec;
    d.acceptor.close(ec);
    d.feed_timer.cancel();
    d.status_timer.cancel();
    d.persist_timer.cancel();
  });
  for (auto& s : d.live_sessions()) s->shutdown();
  // Let the close handlers run briefly, then stop whatever is still pending (keep-alive reads).
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(200);
  while (std::chrono::steady_clock::now() < deadline && !d.live_sessions().empty())
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  d.ioc.stop();
  for (auto& t : d.threads) t.join();
  d.threads.clear();
  d.write_state();  // a change still waiting for its quiet period
  const auto configs = d.hub.output_configs();
  for (std::size_t i = 0; i < configs.size(); ++i)
    if (configs[i].type == kLiveFeedType) {
      d.hub.remove_output(i);
      break;
    }
}

std::uint16_t Server::port() const { return impl_->bound_port; }
bool Server::token_required() const { return impl_->token_required; }
const std::string& Server::token() const { return impl_->options.token; }

std::string Server::url() const {
  std::string u = "http://" + impl_->url_host + ":" + std::to_string(impl_->bound_port) + "/";
  if (impl_->token_required) u += "?token=" + impl_->options.token;
  return u;
}

}  // namespace mh::server
