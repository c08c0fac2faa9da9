// The network side of `lodglobe serve`, and the only translation unit that includes Beast (each one
// costs ~20 s to compile here). Shaped like Beast's advanced server: a listener, one strand per
// connection (the accepted socket's executor), an http_session that turns into a websocket_session
// on upgrade, explicit timeouts on every operation, limits on every input; but with one io_context
// per network thread (as nginx has one event loop per worker) instead of one shared by all: the
// listener hands each accepted socket to the next context in turn, and a connection lives on that
// thread for its whole life. Measured with bench_serve (64 WebSocket clients, 2 cores): a shared
// context run by 2 threads spent a third more CPU per byte than one thread alone (futex wakeups and
// scheduler-lock handoffs between the threads on every completion); separate contexts do not.
// Request logic lives in router.cpp and the stream protocol in stream_protocol.cpp; this file
// only moves bytes, enforces limits and time, and keeps the books.
#include <sys/resource.h>
#include <sys/sendfile.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <sys/socket.h>
#include <sys/uio.h>

#include <optional>
#include <boost/asio/dispatch.hpp>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/io_context.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/signal_set.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/asio/thread_pool.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <cstdio>
#include <mutex>
#include <thread>
#include <unordered_map>

#include "log.hpp"
#include "lodglobe/mesh.hpp"
#include "router.hpp"
#include "server.hpp"
#include "stream_protocol.hpp"

namespace lodglobe::serve {

namespace {

namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;
using nlohmann::json;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// One open TCP connection, for --max-connections and /metrics. Moves with the socket from the HTTP
// session to the WebSocket session on upgrade, so a connection is counted once for its whole life.
class ConnectionSlot {
 public:
  explicit ConnectionSlot(std::atomic<int64_t>* counter) : c_(counter) { ++*c_; }
  ConnectionSlot(ConnectionSlot&& o) noexcept : c_(std::exchange(o.c_, nullptr)) {}
  ConnectionSlot& operator=(ConnectionSlot&&) = delete;
  ~ConnectionSlot() {
    if (c_) --*c_;
  }

 private:
  std::atomic<int64_t>* c_;
};

// What shutdown needs from every live session: finish what you are doing and close, on your strand.
struct Session {
  virtual ~Session() = default;
  virtual void stop() = 0;
};

class Server {
 public:
  explicit Server(const ServerConfig& cfg);
  int run();

  const ServerConfig& cfg() const { return cfg_; }
  const Router& router() const { return router_; }
  Metrics& metrics() { return metrics_; }
  bool stopping() const { return stopping_.load(); }

  void add(const std::shared_ptr<Session>& s) {
    std::lock_guard g(mu_);
    sessions_[s.get()] = s;
  }
  void remove(Session* s) {
    std::lock_guard g(mu_);
    sessions_.erase(s);
  }

 private:
  void accept();
  void on_accept(beast::error_code ec, tcp::socket socket);
  void begin_shutdown(int signal);
  void watch_shutdown(Clock::time_point deadline);
  size_t session_count() {
    std::lock_guard g(mu_);
    return sessions_.size();
  }

  // Declaration order is destruction order reversed: everything a handler can touch outlives the
  // io_context (whose destructor destroys pending handlers, and with them the last sessions).
  ServerConfig cfg_;
  unsigned threads_;
  Catalog catalog_;
  Metrics metrics_;
  MeshCache cache_;
  std::mutex mu_;
  std::unordered_map<Session*, std::weak_ptr<Session>> sessions_;
  std::atomic<int64_t> over_limit_{0};  // connections being answered 503
  std::atomic<bool> stopping_{false};
  // contexts_[0] also runs the listener, the signal set and the shutdown watchdog. Each has a work
  // guard until shutdown, so that a thread with no connection yet does not return from run().
  std::vector<std::unique_ptr<net::io_context>> contexts_;
  std::vector<net::executor_work_guard<net::io_context::executor_type>> keep_running_;
  size_t next_context_ = 0;  // the listener's round-robin position (touched only by the listener)
  net::thread_pool compute_;  // mesh_at and encoders: never on the network threads
  // ServerConfig::warm_values: started by the loader once the data is in, joined in run().
  std::thread warm_;
  std::atomic<bool> warm_cancel_{false};
  void warm_values();
  Router router_;
  tcp::acceptor acceptor_;
  net::signal_set signals_;
  net::steady_timer watchdog_;
};


// ---------------------------------------------------------------------------------------------
// The WebSocket stream's next layer, which also writes the session's own frames.
//
// Beast's websocket stream writes one message per async_write and reports it only when the
// kernel has taken all of it; the session then makes the next one. bench_serve measured where that
// leaves a fresh connection (server/README.md, "How the messages are written"): nginx hands a whole
// file to the kernel in one go while the new connection's window is still small, and the kernel
// then transmits the rest from inside the client's reads, on one core, with no wakeups; a
// WebSocket stream that waits for each message's completion before the next pushes its later
// batches itself. So the session's messages (hello, base, batches, done) do not go through Beast:
// write_frames() takes them from a FrameSource one after another and writes each as one
// WebSocket frame (server frames are unmasked: FIN, opcode, minimal length, then the bytes) with
// sendmsg for the headers and sendfile(2) from the data set's file for the payload, under TCP_CORK
// while the run lasts, as long as the socket takes them, and waits for writability only when it
// does not. Nothing is copied or queued in the process: the source makes a message only when the
// previous one is wholly in the kernel, so a client message (pause, target) applies from the next
// message the kernel has not taken, as before. A session holds one frame header (<= 542 bytes)
// and one small JSON string at most.
//
// Beast still writes through here: the handshake response, pings, pongs, close frames (each at most
// 127 bytes, one write_some) and the session's error message (only while no frames are being
// written). The two never interleave on the wire: Beast's write waits while one of the session's
// frames is part-written, and the session starts no frame while Beast's is, or while one waits.

// One of the session's messages as a frame: the WebSocket frame header, then the message as
// StreamCursor made it (its batch header or its text, then its payload, a view of the mapping).
struct OutFrame {
  std::array<uint8_t, kWebSocketFrameHeaderMax> ws{};
  size_t ws_size = 0;
  StreamCursor::Message msg;
};

// The session's side of write_frames().
struct FrameSource {
  virtual ~FrameSource() = default;
  virtual bool next_frame(OutFrame& f) = 0;  // false: nothing more to send now
  virtual void frame_written(const OutFrame& f) = 0;
  // Called inline, from write_frames or a completion, once next_frame has said no (or on an error).
  virtual void frames_finished(beast::error_code ec) = 0;
};

class MappedStream {
 public:
  using executor_type = beast::tcp_stream::executor_type;

  explicit MappedStream(beast::tcp_stream&& s) : next_(std::move(s)) {}

  executor_type get_executor() noexcept { return next_.get_executor(); }
  beast::tcp_stream& next_layer() noexcept { return next_; }
  const beast::tcp_stream& next_layer() const noexcept { return next_; }

  // Payloads in [bytes.data(), + size) are sent from `fd` at the same offset (fd < 0: copied).
  void set_source(std::span<const uint8_t> bytes, int fd) {
    map_ = bytes;
    fd_ = fd;
  }

  // The handshake response is held with the first run of frames: the client then wakes once for
  // the 101, the hello and the base together. The run's finish() sends it (or the kernel, 200 ms
  // later, if no frame follows; a failed handshake closes the socket, which sends it too).
  void hold_handshake() {
    cork(true);
    hold_handshake_ = true;
  }

  // Writes source's frames until it has no more (or an error), then calls frames_finished. One
  // call at a time; the source (the session) is kept alive until then.
  void write_frames(std::shared_ptr<FrameSource> source) {
    src_ = std::move(source);
    if (!next_.socket().non_blocking()) {  // sendfile follows the socket's own mode
      beast::error_code ec;
      next_.socket().non_blocking(true, ec);
      if (ec) return finish(ec);
    }
    continue_frames();
  }

  template <class MutableBuffers, class Handler>
  auto async_read_some(const MutableBuffers& b, Handler&& h) {
    return next_.async_read_some(b, std::forward<Handler>(h));
  }

  template <class ConstBuffers, class Handler>
  auto async_write_some(const ConstBuffers& b, Handler&& h) {
    return net::async_initiate<Handler, void(beast::error_code, size_t)>(
        [this](auto handler, const ConstBuffers& buffers) {
          WriteOp<ConstBuffers, std::decay_t<decltype(handler)>>(std::move(handler), *this, buffers);
        },
        h, b);
  }

 private:
  void finish(beast::error_code ec) {
    frame_open_ = false;
    cork(false);  // what is queued leaves now
    auto s = std::move(src_);
    s->frames_finished(ec);
  }

  void continue_frames() {
    for (;;) {
      if (!frame_open_) {
        if (beast_frame_open_ || beast_waiting_ > 0) {  // Beast's frame first; its write resumes us
          frames_paused_ = true;
          return;
        }
        if (!src_->next_frame(cur_)) return finish({});
        cork(true);
        frame_open_ = true;
        head_sent_ = payload_sent_ = 0;
      }
      const int r = send_frame_part();
      if (r < 0) return finish(beast::error_code(errno, boost::system::system_category()));
      if (r == 0) {
        next_.socket().async_wait(tcp::socket::wait_write, [this, keep = src_](beast::error_code ec) {
          if (ec) return finish(ec);
          continue_frames();
        });
        return;
      }
      frame_open_ = false;
      src_->frame_written(cur_);
    }
  }

  // TCP_CORK while a run of frames is written: the kernel sends full segments instead of one (or
  // two) per frame and sendfile call; finish() uncorks, so the last frame of a run leaves at once.
  void cork(bool on) {
    if (corked_ == on) return;
    const int v = on ? 1 : 0;
    ::setsockopt(next_.socket().native_handle(), IPPROTO_TCP, TCP_CORK, &v, sizeof v);  // a hint: failure is harmless
    corked_ = on;
  }

  // As much of the current frame as the socket takes now: 1 all of it, 0 would block, -1 error.
  int send_frame_part() {
    const int sock = next_.socket().native_handle();
    const StreamCursor::Message& m = cur_.msg;
    // Before the payload: the frame header, then the batch header or the text.
    const std::span<const uint8_t> parts[2] = {
        {cur_.ws.data(), cur_.ws_size},
        m.binary ? std::span<const uint8_t>(m.header.data(), m.header_size)
                 : std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(m.text.data()), m.text.size())};
    const size_t head = parts[0].size() + parts[1].size();
    while (head_sent_ < head) {
      iovec iov[2];
      size_t n = 0, skip = head_sent_;
      for (const auto& part : parts) {
        if (skip >= part.size()) {
          skip -= part.size();
          continue;
        }
        iov[n++] = iovec{const_cast<uint8_t*>(part.data() + skip), part.size() - skip};
        skip = 0;
      }
      msghdr mh{};
      mh.msg_iov = iov;
      mh.msg_iovlen = n;
      // MSG_MORE: the headers leave in one segment with the payload.
      const ssize_t r = ::sendmsg(sock, &mh, MSG_NOSIGNAL | MSG_DONTWAIT | (m.payload.empty() ? 0 : MSG_MORE));
      if (r < 0) {
        if (errno == EINTR) continue;
        return errno == EAGAIN || errno == EWOULDBLOCK ? 0 : -1;
      }
      head_sent_ += size_t(r);
    }
    const std::span<const uint8_t> payload = m.payload;
    const bool mapped = fd_ >= 0 && payload.data() >= map_.data() && payload.data() + payload.size() <= map_.data() + map_.size();
    while (payload_sent_ < payload.size()) {
      const size_t left = payload.size() - payload_sent_;
      ssize_t r;
      if (mapped) {
        off_t off = off_t(payload.data() - map_.data()) + off_t(payload_sent_);
        r = ::sendfile(sock, fd_, &off, left);
      } else {
        r = ::send(sock, payload.data() + payload_sent_, left, MSG_NOSIGNAL | MSG_DONTWAIT);
      }
      if (r < 0) {
        if (errno == EINTR) continue;
        return errno == EAGAIN || errno == EWOULDBLOCK ? 0 : -1;
      }
      if (r == 0) {  // sendfile at the file's end: the file shrank under the mapping
        errno = EIO;
        return -1;
      }
      payload_sent_ += size_t(r);
    }
    return 1;
  }

  // One attempt at Beast's buffers, non-blocking, with one sendmsg; would_block when nothing went.
  template <class ConstBuffers>
  beast::error_code write_now(const ConstBuffers& buffers, size_t& sent) {
    sent = 0;
    constexpr size_t kMaxIov = 16;
    iovec iov[kMaxIov];
    size_t niov = 0;
    for (auto it = net::buffer_sequence_begin(buffers); it != net::buffer_sequence_end(buffers) && niov < kMaxIov; ++it) {
      const net::const_buffer b = *it;
      if (b.size() > 0) iov[niov++] = iovec{const_cast<void*>(b.data()), b.size()};
    }
    if (niov == 0) return {};
    msghdr mh{};
    mh.msg_iov = iov;
    mh.msg_iovlen = niov;
    ssize_t r;
    do r = ::sendmsg(next_.socket().native_handle(), &mh, MSG_NOSIGNAL | MSG_DONTWAIT);
    while (r < 0 && errno == EINTR);
    if (r < 0) {
      if (errno == EAGAIN || errno == EWOULDBLOCK) return net::error::would_block;
      return beast::error_code(errno, boost::system::system_category());
    }
    sent = size_t(r);
    return {};
  }

  // Beast's composed-operation base: completion through the handler's executor, never inline
  // (complete(false, ...) posts), so a run of writes that all succeed at once does not recurse.
  template <class ConstBuffers, class Handler>
  class WriteOp : public beast::async_base<Handler, executor_type> {
   public:
    WriteOp(Handler&& h, MappedStream& s, const ConstBuffers& b)
        : beast::async_base<Handler, executor_type>(std::move(h), s.get_executor()), s_(s), b_(b) {
      (*this)({}, false);
    }
    void operator()(beast::error_code ec, bool cont = true) {
      size_t n = 0;
      if (!ec) {
        if (s_.frame_open_) {  // one of the session's frames is part-written: after it
          if (!waiting_) ++s_.beast_waiting_;
          waiting_ = true;
          s_.next_.socket().async_wait(tcp::socket::wait_write, std::move(*this));
          return;
        }
        if (waiting_) --s_.beast_waiting_;
        waiting_ = false;
        s_.beast_frame_open_ = true;
        ec = s_.write_now(b_, n);
        if (ec == net::error::would_block) {
          s_.next_.socket().async_wait(tcp::socket::wait_write, std::move(*this));
          return;
        }
        // All the buffers given: Beast's frame is complete (its frames through here are control
        // frames and short messages, each one write_some); a short write: Beast comes back for the rest.
        if (!ec && n < net::buffer_size(b_)) {
          this->complete(cont, ec, n);
          return;
        }
      }
      if (waiting_) --s_.beast_waiting_;
      waiting_ = false;
      s_.beast_frame_open_ = false;
      if (!s_.src_) {  // no run of the session's frames is being written
        if (s_.hold_handshake_) s_.hold_handshake_ = false;  // the 101: it waits for the first run
        else s_.cork(false);  // anything else Beast writes between runs leaves now
      }
      if (s_.frames_paused_ && s_.beast_waiting_ == 0) {
        s_.frames_paused_ = false;
        net::post(s_.next_.get_executor(), [&s = s_, keep = s_.src_] { s.continue_frames(); });
      }
      this->complete(cont, ec, n);
    }

   private:
    MappedStream& s_;
    ConstBuffers b_;
    bool waiting_ = false;  // counted in beast_waiting_
  };

  beast::tcp_stream next_;
  std::span<const uint8_t> map_;
  int fd_ = -1;
  // The session's frames.
  std::shared_ptr<FrameSource> src_;  // while write_frames runs
  OutFrame cur_;
  bool frame_open_ = false;           // cur_ is part-written
  bool corked_ = false;               // TCP_CORK is set (a run of frames is being written)
  bool hold_handshake_ = false;       // the next Beast write is the handshake response: keep it corked
  bool frames_paused_ = false;        // write_frames waits for Beast's frame
  size_t head_sent_ = 0, payload_sent_ = 0;
  // Beast's frames.
  bool beast_frame_open_ = false;  // Beast's frame is part-written (or its write is pending)
  int beast_waiting_ = 0;          // Beast's writes waiting for the session's frame to complete
};

// Closing the WebSocket tears the TCP connection down the way Beast does for a tcp_stream.
template <class Handler>
void async_teardown(beast::role_type role, MappedStream& s, Handler&& h) {
  using boost::beast::async_teardown;
  async_teardown(role, s.next_layer(), std::forward<Handler>(h));
}
inline void teardown(beast::role_type role, MappedStream& s, beast::error_code& ec) {
  using boost::beast::websocket::teardown;
  teardown(role, s.next_layer().socket(), ec);
}

// ---------------------------------------------------------------------------------------------
// WebSocket session: pumps StreamCursor. Its messages go out through MappedStream::write_frames,
// each made only when the previous one is wholly in the kernel; binary payloads are views of the
// memory mapping. So a session holds one frame header (<= 542 bytes) and one small JSON string at
// most, however slow its reader.

class WebSocketSession : public Session, public FrameSource, public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(beast::tcp_stream&& stream, Server& srv, ConnectionSlot slot, const Dataset& d, StreamStart start,
                   std::string remote)
      : ws_(std::move(stream)), srv_(srv), slot_(std::move(slot)), d_(d), cursor_(d, start), remote_(std::move(remote)) {
    ws_.next_layer().set_source(d.lod->file().bytes(), d.file ? d.file->fd : -1);
  }

  ~WebSocketSession() override {
    srv_.remove(this);
    if (!opened_) return;
    srv_.metrics().ws_closed();
    log_json({{"type", "ws"}, {"dataset", d_.id}, {"remote", remote_}, {"ms", std::llround(seconds_since(start_) * 1000)},
              {"chunks", cursor_.chunks_sent()}, {"records", cursor_.records_sent()}, {"bytes", bytes_sent_},
              {"target_vertices", cursor_.target_vertices()}, {"close_code", close_code_}, {"reason", why_}});
  }

  void run(http::request<http::string_body> req) {
    srv_.add(shared_from_this());
    start_ = Clock::now();
    const ServerConfig& c = srv_.cfg();
    beast::get_lowest_layer(ws_).expires_never();  // the websocket stream keeps its own time from here
    websocket::stream_base::timeout t{};
    // Handshake and close: bounded by the shutdown deadline so that SIGTERM is never held up by a
    // client that does not answer our close frame.
    t.handshake_timeout = std::min<std::chrono::milliseconds>(std::chrono::seconds(5), c.shutdown_timeout * 8 / 10);
    t.idle_timeout = c.ws_idle_timeout;
    t.keep_alive_pings = true;  // a ping at half the idle time; no answer by the end closes it
    ws_.set_option(t);
    ws_.read_message_max(c.ws_message_limit);
    // One frame per message, written from the mapping with one gather write. Beast's default splits
    // every message into 4 KiB frames (its write buffer), one write each: a 30 KB chunk cost eight
    // writes and eight completions.
    ws_.auto_fragment(false);
    ws_.set_option(websocket::stream_base::decorator(
        [](websocket::response_type& r) { r.set(http::field::server, "lodglobe/" LODGLOBE_VERSION); }));
    ws_.next_layer().hold_handshake();
    ws_.async_accept(req, beast::bind_front_handler(&WebSocketSession::on_accept, shared_from_this()));
  }

  void stop() override {
    net::post(ws_.get_executor(), [self = shared_from_this()] { self->close_with(websocket::close_code::going_away, "server shutting down"); });
  }

 private:
  void on_accept(beast::error_code ec) {
    if (ec) {
      log_json({{"type", "ws"}, {"dataset", d_.id}, {"remote", remote_}, {"error", "handshake failed"}, {"detail", ec.message()}});
      return;
    }
    opened_ = true;
    srv_.metrics().ws_opened();
    if (srv_.stopping()) close_with(websocket::close_code::going_away, "server shutting down");
    read();
    pump();
  }

  void read() {
    ws_.async_read(rbuf_, beast::bind_front_handler(&WebSocketSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, size_t) {
    if (ec) {
      if (ec == websocket::error::closed) {
        if (close_code_ == 0) {
          close_code_ = ws_.reason().code;
          why_ = "client closed";
        }
      } else if (ec == websocket::error::message_too_big) {
        close_code_ = websocket::close_code::too_big;  // Beast has sent the close frame with 1009
        why_ = "client message over " + std::to_string(srv_.cfg().ws_message_limit) + " bytes";
      } else if (ec == beast::error::timeout) {
        why_ = "idle timeout (no pong)";
      } else if (why_.empty()) {
        why_ = ec.message();
      }
      return;
    }
    if (!ws_.got_text()) {
      refuse(websocket::close_code::policy_error, "binary messages from the client are not part of the protocol");
      return;
    }
    const std::string text = beast::buffers_to_string(rbuf_.data());
    rbuf_.consume(rbuf_.size());
    std::optional<std::string> why;
    try {
      why = cursor_.on_message(text);
    } catch (const std::exception& e) {
      close_with(websocket::close_code::internal_error, std::string("internal error: ") + e.what());
      return;
    }
    if (why) {
      refuse(websocket::close_code::policy_error, *why);
      return;
    }
    read();
    pump();
  }

  void refuse(websocket::close_code code, const std::string& why) {
    pending_error_ = json{{"type", "error"}, {"error", "bad message"}, {"detail", why}}.dump();
    close_with(code, why);
  }

  void close_with(websocket::close_code code, std::string why) {
    if (closing_) return;
    closing_ = true;
    close_code_ = uint16_t(code);
    why_ = why;
    if (why.size() > 123) why.resize(123);  // a close frame's reason is at most 123 bytes
    close_reason_ = websocket::close_reason(code, why);
    pump();
  }

  void pump() {
    if (writing_ || close_started_ || !opened_) return;
    if (!pending_error_.empty()) {  // through Beast: no session frame is being written
      writing_ = true;
      error_text_ = std::move(pending_error_);
      pending_error_.clear();
      ws_.text(true);
      ws_.async_write(net::buffer(error_text_), beast::bind_front_handler(&WebSocketSession::on_error_written, shared_from_this()));
    } else if (closing_) {
      close_started_ = true;
      ws_.async_close(close_reason_, beast::bind_front_handler(&WebSocketSession::on_close, shared_from_this()));
    } else {
      writing_ = true;
      ws_.next_layer().write_frames(shared_from_this());
    }
  }

  // FrameSource: the cursor's next message as a frame, unless an error message or the close must
  // go first.
  bool next_frame(OutFrame& f) override {
    if (closing_ || !pending_error_.empty()) return false;
    std::optional<StreamCursor::Message> m;
    try {
      m = cursor_.next();
    } catch (const std::exception& e) {  // never expected: the files were validated at load time
      close_with(websocket::close_code::internal_error, std::string("internal error: ") + e.what());
      return false;
    }
    if (!m) return false;  // paused or done: a client message or stop() will pump again
    f.msg = std::move(*m);
    f.ws_size = websocket_frame_header(f.ws.data(), f.msg.binary, f.msg.bytes());
    return true;
  }

  void frame_written(const OutFrame& f) override {
    count_sent(f.msg.bytes(), f.msg.records, f.msg.chunks);
    if (f.msg.base) srv_.metrics().ws_time_to_base(seconds_since(start_));
  }

  void count_sent(uint64_t bytes, uint64_t records, uint64_t chunks) {
    bytes_sent_ += bytes;
    srv_.metrics().ws_sent(bytes, records, chunks);
  }

  void frames_finished(beast::error_code ec) override {
    writing_ = false;
    if (ec) {
      if (why_.empty()) why_ = "write failed: " + ec.message();
      return;
    }
    // next_frame said no. For an error message or the close: send it now. Otherwise the stream is
    // paused or done, and a client message or stop() pumps again (pumping here would spin).
    if (closing_ || !pending_error_.empty()) pump();
  }

  void on_error_written(beast::error_code ec, size_t n) {
    writing_ = false;
    if (ec) {
      if (why_.empty()) why_ = "write failed: " + ec.message();
      return;
    }
    count_sent(n, 0, 0);
    pump();
  }

  void on_close(beast::error_code ec) {
    if (ec && why_.empty()) why_ = "close failed: " + ec.message();
  }

  websocket::stream<MappedStream> ws_;
  Server& srv_;
  ConnectionSlot slot_;
  const Dataset& d_;
  StreamCursor cursor_;
  std::string remote_;
  beast::flat_buffer rbuf_;
  std::string pending_error_, error_text_;
  websocket::close_reason close_reason_;
  bool opened_ = false, writing_ = false, closing_ = false, close_started_ = false;
  Clock::time_point start_;
  uint64_t bytes_sent_ = 0;
  uint16_t close_code_ = 0;
  std::string why_;
};

// ---------------------------------------------------------------------------------------------
// HTTP session: keep-alive requests one at a time. Waiting for a request's first byte is bounded by
// the keep-alive timeout; from that byte, the whole head (and body) must arrive within the request
// timeout — a slowloris client dripping a header line a second is cut off there.

class HttpSession : public Session, public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, Server& srv, ConnectionSlot slot, bool over_limit)
      : stream_(std::move(socket)), srv_(srv), slot_(std::move(slot)), over_limit_(over_limit) {
    beast::error_code ec;
    const auto ep = stream_.socket().remote_endpoint(ec);
    if (!ec) remote_ = ep.address().to_string() + ":" + std::to_string(ep.port());
  }
  ~HttpSession() override { srv_.remove(this); }

  void start() {
    srv_.add(shared_from_this());
    net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::wait_for_request, shared_from_this()));
  }

  void stop() override {
    net::post(stream_.get_executor(), [self = shared_from_this()] {
      self->stop_requested_ = true;
      if (self->idle_) self->close();  // between requests: nothing to finish
    });
  }

 private:
  void wait_for_request() {
    if (stop_requested_) return close();
    if (buffer_.size() > 0) return read_request();  // pipelined bytes already here
    idle_ = true;
    stream_.expires_after(first_ ? srv_.cfg().request_timeout : srv_.cfg().keepalive_timeout);
    stream_.async_read_some(buffer_.prepare(4096), beast::bind_front_handler(&HttpSession::on_first_bytes, shared_from_this()));
  }

  void on_first_bytes(beast::error_code ec, size_t n) {
    idle_ = false;
    if (ec) return close();  // closed by the client, timed out idle, or stopped
    buffer_.commit(n);
    read_request();
  }

  void read_request() {
    first_ = false;
    parser_.emplace();
    parser_->header_limit(uint32_t(srv_.cfg().header_limit));
    parser_->body_limit(srv_.cfg().body_limit);
    stream_.expires_after(srv_.cfg().request_timeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, size_t) {
    start_ = Clock::now();
    if (ec == beast::error::timeout) {
      // tcp_stream has closed the socket: a response would not get through.
      log_json({{"type", "http"}, {"remote", remote_}, {"error", "request timeout"},
                {"detail", "request head not complete within " + std::to_string(srv_.cfg().request_timeout.count()) + " ms"}});
      return;
    }
    if (ec == http::error::end_of_stream || ec == net::error::operation_aborted || ec == net::error::connection_reset) return close();
    if (ec == http::error::header_limit)
      return fail(431, "request header fields too large",
                  "the request line and headers must fit in " + std::to_string(srv_.cfg().header_limit) + " bytes");
    if (ec == http::error::body_limit)
      return fail(413, "payload too large", "request bodies are limited to " + std::to_string(srv_.cfg().body_limit) + " bytes");
    if (ec && ec.category() == http::make_error_code(http::error::bad_target).category())
      return fail(400, "bad request", "malformed HTTP request: " + ec.message());
    if (ec) return close();

    auto& req = parser_->get();
    method_ = std::string(req.method_string());
    target_ = std::string(req.target());
    head_ = req.method() == http::verb::head;
    keep_alive_ = req.keep_alive();
    if (over_limit_) {
      srv_.metrics().connections_rejected++;
      HttpResponse r = error_response(503, "too many connections",
                                      "the server is at --max-connections " + std::to_string(srv_.cfg().max_connections) + "; retry shortly");
      r.headers.emplace_back("Retry-After", "1");
      r.close = true;
      return write(std::move(r));
    }
    if (srv_.stopping()) {
      HttpResponse r = error_response(503, "shutting down", "the server is stopping");
      r.close = true;
      return write(std::move(r));
    }
    const HttpRequest hr{method_, target_, std::string(req[http::field::if_none_match]), std::string(req[http::field::range]),
                         std::string(req[http::field::accept_encoding])};
    if (websocket::is_upgrade(req)) return upgrade(hr);
    srv_.router().handle(hr, [self = shared_from_this()](HttpResponse r) {
      // Possibly on a compute thread: back to this connection's strand.
      net::dispatch(self->stream_.get_executor(), [self, r = std::move(r)]() mutable { self->write(std::move(r)); });
    });
  }

  void upgrade(const HttpRequest& hr) {
    auto target = srv_.router().stream_target(hr);
    if (auto* err = std::get_if<HttpResponse>(&target)) {
      err->route = "stream";
      err->close = true;
      return write(std::move(*err));
    }
    const auto& st = std::get<Router::StreamTarget>(target);
    StreamStart start;
    try {
      start = parse_stream_query(*st.dataset, st.query);
    } catch (const BadParameter& e) {
      HttpResponse r = error_response(400, "bad parameter", e.detail);
      r.route = "stream";
      r.close = true;
      return write(std::move(r));
    }
    srv_.metrics().observe_request("stream", 101, seconds_since(start_), 0);
    auto ws = std::make_shared<WebSocketSession>(std::move(stream_), srv_, std::move(slot_), *st.dataset, start, remote_);
    ws->run(parser_->release());
  }

  void fail(int status, std::string error, std::string detail) {
    HttpResponse r = error_response(status, std::move(error), std::move(detail));
    r.close = true;  // the rest of the stream cannot be trusted to be a request boundary
    write(std::move(r));
  }

  void write(HttpResponse r) {
    res_ = {};
    res_.version(11);
    res_.result(unsigned(r.status));
    res_.set(http::field::server, "lodglobe/" LODGLOBE_VERSION);
    if (!r.content_type.empty()) res_.set(http::field::content_type, r.content_type);
    for (const auto& [k, v] : r.headers) res_.set(k, v);
    res_.keep_alive(keep_alive_ && !r.close && !srv_.stopping() && !stop_requested_);
    const bool bodiless = r.status == 304 || r.status == 204;
    if (bodiless) {
      bytes_ = 0;
    } else if (head_) {
      res_.content_length(r.size);  // what a GET would send; no body
      bytes_ = 0;
    } else {
      res_.body() = beast::span<const char>(r.data, r.size);
      res_.prepare_payload();
      bytes_ = r.size;
    }
    keep_ = std::move(r.keep);
    status_ = r.status;
    route_ = r.route;
    // Writing a large mesh to a slow reader takes a while; a reader that stops is still cut off.
    stream_.expires_after(std::max<std::chrono::milliseconds>(std::chrono::seconds(30), srv_.cfg().request_timeout));
    http::async_write(stream_, res_, beast::bind_front_handler(&HttpSession::on_write, shared_from_this()));
  }

  void on_write(beast::error_code ec, size_t) {
    const double s = seconds_since(start_);
    srv_.metrics().observe_request(route_, status_, s, bytes_);
    log_json({{"type", "http"}, {"remote", remote_}, {"method", method_}, {"target", target_}, {"status", status_},
              {"bytes", bytes_}, {"ms", std::round(s * 1e5) / 100}, {"route", route_}});
    keep_.reset();
    if (ec) return close();
    if (!res_.keep_alive()) return linger_close();
    wait_for_request();
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    stream_.close();
  }

  // After a response that ends the connection: stop sending, then read and drop what the client
  // is still sending for a moment before closing. Closing with unread bytes makes the kernel send
  // a reset, which can destroy our error response (413, 431) before the client has read it.
  void linger_close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
    if (ec) return stream_.close();
    buffer_.clear();
    drained_ = 0;
    drain();
  }
  void drain() {
    stream_.expires_after(std::chrono::seconds(1));
    stream_.async_read_some(buffer_.prepare(16 * 1024), [self = shared_from_this()](beast::error_code ec, size_t n) {
      self->buffer_.clear();
      self->drained_ += n;
      if (ec || self->drained_ > (1u << 20)) return self->stream_.close();
      self->drain();
    });
  }

  beast::tcp_stream stream_;
  Server& srv_;
  ConnectionSlot slot_;
  const bool over_limit_;
  std::string remote_ = "?";
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
  http::response<http::span_body<const char>> res_;
  std::shared_ptr<const void> keep_;  // owns what res_'s body points at until the write completes
  std::string method_, target_, route_;
  int status_ = 0;
  uint64_t bytes_ = 0;
  size_t drained_ = 0;
  bool head_ = false, keep_alive_ = false, first_ = true, idle_ = false, stop_requested_ = false;
  Clock::time_point start_;
};

// ---------------------------------------------------------------------------------------------

unsigned pick_threads(unsigned t) { return t ? t : std::max(1u, std::thread::hardware_concurrency()); }

// Concurrency hint 1: each context is run by one thread (other threads still post to it: the
// compute pool's results, stop() at shutdown; Asio keeps its locks for that).
std::vector<std::unique_ptr<net::io_context>> make_contexts(unsigned n) {
  std::vector<std::unique_ptr<net::io_context>> v;
  for (unsigned i = 0; i < n; ++i) v.push_back(std::make_unique<net::io_context>(1));
  return v;
}

Server::Server(const ServerConfig& cfg)
    : cfg_(cfg),
      threads_(pick_threads(cfg.threads)),
      cache_(cfg.cache_bytes),
      contexts_(make_contexts(threads_)),
      compute_(threads_),
      router_(catalog_, cache_, metrics_, RouterConfig{cfg.web_dir}, [this](std::function<void()> f) { net::post(compute_, std::move(f)); }),
      acceptor_(net::make_strand(*contexts_[0])),
      signals_(*contexts_[0], SIGINT, SIGTERM),
      watchdog_(*contexts_[0]) {
  catalog_.keyframes().set_budget(cfg.keyframe_bytes);
  catalog_.keyframes().set_two_threads_when_alone(cfg.decode_threads == 2);
  for (auto& c : contexts_) keep_running_.push_back(net::make_work_guard(*c));
}

int Server::run() {
  beast::error_code ec;
  std::string host = cfg_.host;
  if (host == "localhost") host = "127.0.0.1";
  if (host.empty() || host == "*") host = "0.0.0.0";
  const auto address = net::ip::make_address(host, ec);
  if (ec) throw InputError("--listen: '" + cfg_.host + "' is not an IP address (use e.g. 127.0.0.1:8080 or 0.0.0.0:8080)");
  const tcp::endpoint ep(address, cfg_.port);
  const std::string where = cfg_.host + ":" + std::to_string(cfg_.port);
  if (acceptor_.open(ep.protocol(), ec); ec) throw InputError("cannot listen on " + where + ": " + ec.message());
  acceptor_.set_option(net::socket_base::reuse_address(true), ec);
  if (acceptor_.bind(ep, ec); ec) throw InputError("cannot listen on " + where + ": " + ec.message());
  if (acceptor_.listen(net::socket_base::max_listen_connections, ec); ec) throw InputError("cannot listen on " + where + ": " + ec.message());
  const auto bound = acceptor_.local_endpoint();
  std::string shown = bound.address().to_string();
  if (bound.address().is_v6()) shown = "[" + shown + "]";
  const std::string url = "http://" + shown + ":" + std::to_string(bound.port()) + "/";
  std::printf("lodglobe serve: listening on %s\n", url.c_str());
  std::fflush(stdout);
  log_json({{"type", "listen"}, {"url", url}, {"threads", threads_}, {"data", cfg_.data_dir.string()},
            {"web", cfg_.web_dir ? cfg_.web_dir->string() : ""}, {"cache_bytes", cfg_.cache_bytes}, {"keyframe_bytes", cfg_.keyframe_bytes},
            {"max_connections", cfg_.max_connections}});

  // Load in the background: /healthz answers at once, /readyz turns 200 when the data is in.
  net::post(compute_, [this] {
    catalog_.load_dir(cfg_.data_dir);
    metrics_.datasets_loaded = catalog_.all().size();
    metrics_.datasets_failed = catalog_.failed();
    catalog_.mark_ready();
    log_json({{"type", "ready"}, {"datasets", catalog_.all().size()}, {"failed", catalog_.failed()}});
    if (cfg_.warm_values && !stopping_ && !catalog_.all().empty()) warm_ = std::thread([this] { warm_values(); });
  });
  signals_.async_wait([this](beast::error_code e, int sig) {
    if (!e) begin_shutdown(sig);
  });
  accept();

  std::vector<std::thread> pool;
  for (unsigned i = 1; i < threads_; ++i) pool.emplace_back([this, i] { contexts_[i]->run(); });
  contexts_[0]->run();
  for (auto& t : pool) t.join();
  compute_.stop();
  compute_.join();  // the loader has finished: warm_ is set if it was started
  warm_cancel_ = true;
  if (warm_.joinable()) warm_.join();
  log_json({{"type", "exit"}, {"status", 0}});
  return 0;
}

void Server::accept() {
  net::io_context& home = *contexts_[next_context_++ % contexts_.size()];
  acceptor_.async_accept(net::make_strand(home), beast::bind_front_handler(&Server::on_accept, this));
}

void Server::on_accept(beast::error_code ec, tcp::socket socket) {
  if (ec) {
    if (ec == net::error::operation_aborted || stopping_) return;
    log_json({{"type", "accept"}, {"error", ec.message()}});  // e.g. EMFILE: keep accepting
  } else {
    const int64_t open = metrics_.connections_open.load(), rejecting = over_limit_.load();
    const int64_t max = int64_t(cfg_.max_connections);
    if (open + rejecting >= 2 * max + 16) {
      // Beyond even the 503 budget: drop without a word rather than spend memory on a flood.
      metrics_.connections_rejected++;
      beast::error_code ignore;
      socket.close(ignore);
    } else if (open >= max) {
      std::make_shared<HttpSession>(std::move(socket), *this, ConnectionSlot(&over_limit_), true)->start();
    } else {
      std::make_shared<HttpSession>(std::move(socket), *this, ConnectionSlot(&metrics_.connections_open), false)->start();
    }
  }
  if (!stopping_) accept();
}

// Compare mode asks for a data set's values at n, and the first answer decodes the whole stream
// (4 s for the demo's level-8 file): done here once per data set ahead of time, at the lowest CPU
// priority (a thread's nice value on Linux), so that the server's streams and /mesh requests come
// first. (A browser on the same machine, in another session, still shares the cores with it: why
// --warm is off by default.) Stops between two chunks when the server does.
void Server::warm_values() {
  ::setpriority(PRIO_PROCESS, id_t(::syscall(SYS_gettid)), 19);  // a hint: failure is harmless
  for (const auto& d : catalog_.all()) {
    if (warm_cancel_) break;
    const auto t0 = Clock::now();
    try {
      const size_t bytes = router_.warm_values(*d, warm_cancel_);
      log_json({{"type", "warm"}, {"dataset", d->id}, {"vertices", d->n()}, {"bytes", bytes},
                {"ms", std::llround(seconds_since(t0) * 1000)}});
    } catch (const DecodeCancelled&) {
      log_json({{"type", "warm"}, {"dataset", d->id}, {"status", "cancelled"}});
      break;
    } catch (const std::exception& e) {
      log_json({{"type", "warm"}, {"dataset", d->id}, {"error", e.what()}});
    }
  }
}

void Server::begin_shutdown(int signal) {
  stopping_ = true;
  warm_cancel_ = true;
  const auto deadline = Clock::now() + cfg_.shutdown_timeout;
  log_json({{"type", "shutdown"}, {"signal", signal == SIGTERM ? "SIGTERM" : "SIGINT"}, {"sessions", session_count()},
            {"deadline_ms", cfg_.shutdown_timeout.count()}});
  net::post(acceptor_.get_executor(), [this] {
    beast::error_code ec;
    acceptor_.close(ec);
  });
  std::vector<std::shared_ptr<Session>> live;
  {
    std::lock_guard g(mu_);
    for (auto& [p, w] : sessions_)
      if (auto s = w.lock()) live.push_back(std::move(s));
  }
  for (auto& s : live) s->stop();
  live.clear();
  watch_shutdown(deadline);
}

void Server::watch_shutdown(Clock::time_point deadline) {
  watchdog_.expires_after(std::chrono::milliseconds(20));
  watchdog_.async_wait([this, deadline](beast::error_code) {
    const size_t left = session_count();
    if (left == 0 || Clock::now() >= deadline) {
      if (left) log_json({{"type", "shutdown"}, {"warning", "deadline passed"}, {"sessions_dropped", left}});
      keep_running_.clear();
      for (auto& c : contexts_) c->stop();
      return;
    }
    watch_shutdown(deadline);
  });
}

}  // namespace

int run_server(const ServerConfig& config) {
  Server server(config);
  return server.run();
}

}  // namespace lodglobe::serve
