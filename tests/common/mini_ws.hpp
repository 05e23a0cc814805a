// A minimal WebSocket client on a plain socket (RFC 6455 framing, client frames masked), for the view tests and
// benchmark: what a browser client would never send (malformed frames, binary messages, oversized text), and a
// client that stops reading (a small receive buffer and no reads). Blocking, one thread.
#pragma once

#include <pbd/view/protocol.hpp>

#include <nlohmann/json.hpp>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <optional>
#include <string>

namespace pbd::test {

class MiniWs {
public:
  MiniWs(uint16_t port, int rcvbuf = 0, const char* subprotocol = pbd::view::kSubprotocol) {
    fd_ = ::socket(AF_INET, SOCK_STREAM, 0);
    if (rcvbuf > 0) ::setsockopt(fd_, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) return;
    std::string req = "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                      "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n";
    if (subprotocol) req += std::string("Sec-WebSocket-Protocol: ") + subprotocol + "\r\n";
    req += "\r\n";
    write_all(req);
    // the response headers
    while (buf_.find("\r\n\r\n") == std::string::npos)
      if (!fill(5000)) return;
    const size_t end = buf_.find("\r\n\r\n") + 4;
    response_ = buf_.substr(0, end);
    buf_.erase(0, end);
    open_ = response_.rfind("HTTP/1.1 101", 0) == 0;
  }
  ~MiniWs() {
    if (fd_ >= 0) ::close(fd_);
  }
  bool open() const { return open_; }
  const std::string& response() const { return response_; }

  void send(uint8_t opcode, const std::string& payload) {
    std::string f;
    f.push_back(static_cast<char>(0x80 | opcode));
    const size_t n = payload.size();
    if (n < 126) {
      f.push_back(static_cast<char>(0x80 | n));
    } else if (n < 65536) {
      f.push_back(static_cast<char>(0x80 | 126));
      f.push_back(static_cast<char>(n >> 8));
      f.push_back(static_cast<char>(n & 0xff));
    } else {
      f.push_back(static_cast<char>(0x80 | 127));
      for (int i = 7; i >= 0; --i) f.push_back(static_cast<char>((static_cast<uint64_t>(n) >> (8 * i)) & 0xff));
    }
    const uint8_t mask[4] = {0x12, 0x34, 0x56, 0x78};
    for (uint8_t m : mask) f.push_back(static_cast<char>(m));
    for (size_t i = 0; i < n; ++i) f.push_back(static_cast<char>(payload[i] ^ mask[i % 4]));
    write_all(f);
  }
  void text(const std::string& s) { send(0x1, s); }

  /// The next frame (opcode, payload); false on timeout or a closed socket.
  bool frame(uint8_t& opcode, std::string& payload, int timeout_ms = 10000) {
    for (;;) {
      if (buf_.size() >= 2) {
        const auto b = reinterpret_cast<const uint8_t*>(buf_.data());
        uint64_t n = b[1] & 0x7f;
        size_t h = 2;
        if (n == 126) {
          if (buf_.size() < 4) goto more;
          n = (uint64_t(b[2]) << 8) | b[3];
          h = 4;
        } else if (n == 127) {
          if (buf_.size() < 10) goto more;
          n = 0;
          for (int i = 0; i < 8; ++i) n = (n << 8) | b[2 + i];
          h = 10;
        }
        if (buf_.size() >= h + n) {
          opcode = b[0] & 0x0f;
          payload = buf_.substr(h, n);
          buf_.erase(0, h + n);
          return true;
        }
      }
    more:
      if (!fill(timeout_ms)) return false;
    }
  }
  /// The next text frame whose op is `op` (other frames skipped).
  std::optional<nlohmann::json> next(const std::string& op, int timeout_ms = 10000) {
    uint8_t code;
    std::string p;
    while (frame(code, p, timeout_ms)) {
      if (code == 0x8) {
        closed_code_ = p.size() >= 2 ? (uint8_t(p[0]) << 8 | uint8_t(p[1])) : 0;
        return std::nullopt;
      }
      if (code != 0x1) continue;
      nlohmann::json j = nlohmann::json::parse(p, nullptr, false);
      if (!j.is_discarded() && j.value("op", "") == op) return j;
    }
    return std::nullopt;
  }
  int closed_code() const { return closed_code_; }

private:
  void write_all(const std::string& s) {
    size_t off = 0;
    while (off < s.size()) {
      const ssize_t w = ::send(fd_, s.data() + off, s.size() - off, MSG_NOSIGNAL);
      if (w <= 0) return;
      off += static_cast<size_t>(w);
    }
  }
  bool fill(int timeout_ms) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return false;
    char tmp[65536];
    const ssize_t r = ::recv(fd_, tmp, sizeof tmp, 0);
    if (r <= 0) return false;
    buf_.append(tmp, static_cast<size_t>(r));
    return true;
  }
  int fd_ = -1;
  bool open_ = false;
  std::string buf_, response_;
  int closed_code_ = -1;
};

}  // namespace pbd::test
