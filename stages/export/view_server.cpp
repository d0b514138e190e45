// `sylva-export view`: a tiny loopback HTTP/1.1 server (GET only, one thread per
// connection, Connection: close) for the walk-through page, three.js (and 3d-tiles-renderer)
// from the installed npm packages and the dataset's forest.glb, or its 3D Tiles export
// (tileset.json, meshes.bin, tiles/ under /tileset/). Nothing is fetched from outside.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include "pipeline/core/error.h"
#include "pipeline/core/log.h"
#include "pipeline/dataset/layout.h"
#include "stages/export/stage.h"

namespace sylva::exporter {
namespace {

namespace fs = std::filesystem;

std::string content_type(const fs::path& p) {
  const std::string e = p.extension().string();
  if (e == ".html") return "text/html; charset=utf-8";
  if (e == ".js" || e == ".mjs") return "text/javascript; charset=utf-8";
  if (e == ".glb") return "model/gltf-binary";
  if (e == ".wasm") return "application/wasm";
  if (e == ".json") return "application/json";
  if (e == ".png") return "image/png";
  return "application/octet-stream";
}

// What DATASET holds: forest.glb (served as today), else a tileset: DATASET/tileset.json (a
// `--format 3dtiles -o DIR` folder) or DATASET/export/tileset.json.
struct Served {
  bool tiles = false;
  fs::path tileset_dir;
};
Served served(const ViewOptions& o) {
  Served s;
  if (fs::is_regular_file(o.dataset / dataset::forest_path())) return s;
  for (const fs::path& d : {o.dataset, o.dataset / dataset::kExportDir})
    if (fs::is_regular_file(d / dataset::kTilesetName)) {
      s.tiles = true;
      s.tileset_dir = d;
      return s;
    }
  return s;
}

// Request path → file, or empty when the path is not served. Only plain relative names
// below the served roots are accepted (no "..", no backslashes, no NUL).
fs::path resolve(const std::string& target, const ViewOptions& o, const Served& what) {
  std::string path = target.substr(0, target.find_first_of("?#"));
  if (path.find("..") != std::string::npos || path.find('\\') != std::string::npos ||
      path.find('\0') != std::string::npos)
    return {};
  if (path == "/" || path == "/index.html")
    return o.viewer_dir / (what.tiles ? "tiles.html" : "index.html");
  if (path == "/viewer.js") return o.viewer_dir / "viewer.js";
  if (path == "/tiles.js") return o.viewer_dir / "tiles.js";
  if (path == "/paint_check.js") return o.viewer_dir / "paint_check.js";
  if (path == "/stage.js") return o.viewer_dir / "stage.js";
  if (what.tiles && path.rfind("/tileset/", 0) == 0) return what.tileset_dir / path.substr(9);
  if (path.rfind("/3d-tiles-renderer/", 0) == 0)
    return o.viewer_dir / "node_modules" / "3d-tiles-renderer" / path.substr(19);
  if (path == "/forest.glb") return o.dataset / dataset::forest_path();
  if (path.rfind("/three/", 0) == 0) return o.viewer_dir / "node_modules" / "three" / path.substr(7);
  return {};
}

void send_all(int fd, const std::string& s) {
  size_t off = 0;
  while (off < s.size()) {
    const ssize_t n = ::send(fd, s.data() + off, s.size() - off, MSG_NOSIGNAL);
    if (n <= 0) return;
    off += static_cast<size_t>(n);
  }
}

void respond(int fd, int status, const char* reason, const std::string& type, const std::string& body) {
  std::ostringstream h;
  h << "HTTP/1.1 " << status << ' ' << reason << "\r\nContent-Type: " << type
    << "\r\nContent-Length: " << body.size()
    << "\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n";
  send_all(fd, h.str());
  send_all(fd, body);
}

void handle(int fd, const ViewOptions& o, const Served& what) {
  timeval tv{10, 0};
  setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::string req;
  char buf[4096];
  while (req.find("\r\n\r\n") == std::string::npos && req.size() < 65536) {
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    req.append(buf, static_cast<size_t>(n));
  }
  std::istringstream line(req.substr(0, req.find("\r\n")));
  std::string method, target;
  line >> method >> target;
  if (method.empty()) {
    ::close(fd);
    return;
  }
  if (target == "/favicon.ico") {
    respond(fd, 204, "No Content", "text/plain", "");
  } else if (method != "GET" && method != "HEAD") {
    respond(fd, 405, "Method Not Allowed", "text/plain", "GET only\n");
  } else {
    const fs::path file = resolve(target, o, what);
    std::ifstream in(file, std::ios::binary);
    if (file.empty() || !fs::is_regular_file(file) || !in) {
      respond(fd, 404, "Not Found", "text/plain", "not found: " + target + "\n");
      log::debug("404 ", target);
    } else {
      std::string body((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      respond(fd, 200, "OK", content_type(file), method == "HEAD" ? std::string() : body);
    }
  }
  ::close(fd);
}

}  // namespace

void serve_viewer(const ViewOptions& o) {
  const fs::path glb = o.dataset / dataset::forest_path();
  const Served what = served(o);
  if (!what.tiles && !fs::is_regular_file(glb))
    throw InputError(SourceLoc{glb.string()},
                     "no exported forest here (neither export/forest.glb nor tileset.json); run "
                     "sylva-export first");
  if (what.tiles &&
      !fs::is_regular_file(o.viewer_dir / "node_modules/3d-tiles-renderer/build/index.three.js"))
    throw IoError("3d-tiles-renderer is not installed in " + o.viewer_dir.string() +
                  "/node_modules; run: npm install --prefix " + o.viewer_dir.string());
  if (!fs::is_regular_file(o.viewer_dir / "index.html"))
    throw IoError("viewer page not found in " + o.viewer_dir.string() +
                  " (set --viewer-dir or SYLVA_VIEWER_DIR)");
  if (!fs::is_regular_file(o.viewer_dir / "node_modules/three/build/three.module.js"))
    throw IoError("three.js is not installed in " + o.viewer_dir.string() +
                  "/node_modules; run: npm install --prefix " + o.viewer_dir.string());
  const int server = ::socket(AF_INET, SOCK_STREAM, 0);
  if (server < 0) throw IoError(std::string("socket: ") + std::strerror(errno));
  const int one = 1;
  setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  addr.sin_port = htons(static_cast<uint16_t>(o.port));
  if (::bind(server, reinterpret_cast<sockaddr*>(&addr), sizeof addr) < 0 || ::listen(server, 64) < 0) {
    const std::string why = std::strerror(errno);
    ::close(server);
    throw IoError("cannot listen on 127.0.0.1:" + std::to_string(o.port) + ": " + why +
                  " (choose another --port)");
  }
  socklen_t len = sizeof addr;
  getsockname(server, reinterpret_cast<sockaddr*>(&addr), &len);
  std::cout << "serving http://127.0.0.1:" << ntohs(addr.sin_port) << "/" << std::endl;
  int served = 0;
  for (;;) {
    const int fd = ::accept(server, nullptr, nullptr);
    if (fd < 0) {
      if (errno == EINTR) continue;
      ::close(server);
      throw IoError(std::string("accept: ") + std::strerror(errno));
    }
    std::thread(handle, fd, o, what).detach();
    if (o.max_requests > 0 && ++served >= o.max_requests) break;
  }
  ::close(server);
}

}  // namespace sylva::exporter
