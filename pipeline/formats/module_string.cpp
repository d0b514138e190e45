#include "pipeline/formats/module_string.h"

#include <charconv>
#include <cstdlib>

#include <sys/mman.h>

#include "pipeline/core/atomic_file.h"
#include "pipeline/core/error.h"
#include "pipeline/core/text.h"
#include "pipeline/formats/binary_io.h"

namespace sylva {

void* allocate_module_memory(size_t bytes) {
  constexpr size_t kHuge = size_t{2} << 20;
  void* p = nullptr;
  if (bytes >= kHuge) {
    bytes = (bytes + kHuge - 1) / kHuge * kHuge;
    p = std::aligned_alloc(kHuge, bytes);
#ifdef MADV_HUGEPAGE
    if (p) ::madvise(p, bytes, MADV_HUGEPAGE);  // only advice: failure just means 4 KiB pages
#endif
  } else {
    p = std::malloc(bytes ? bytes : 1);
  }
  if (!p) throw std::bad_alloc();
  return p;
}

void free_module_memory(void* p) noexcept { std::free(p); }

void ModuleString::push(char symbol, std::span<const double> params) {
  SYLVA_CHECK_LE(params.size(), kMaxModuleParams);
  symbols_.push_back(symbol);
  arity_.push_back(static_cast<uint8_t>(params.size()));
  params_.insert(params_.end(), params.begin(), params.end());
}

void ModuleString::append(const ModuleString& o) {
  symbols_.insert(symbols_.end(), o.symbols_.begin(), o.symbols_.end());
  arity_.insert(arity_.end(), o.arity_.begin(), o.arity_.end());
  params_.insert(params_.end(), o.params_.begin(), o.params_.end());
}

void ModuleString::clear() {
  symbols_.clear();
  arity_.clear();
  params_.clear();
}

void ModuleString::reserve(size_t modules, size_t params) {
  symbols_.reserve(modules);
  arity_.reserve(modules);
  params_.reserve(params);
}

std::vector<uint64_t> ModuleString::offsets() const {
  std::vector<uint64_t> off(size() + 1);
  uint64_t acc = 0;
  for (size_t i = 0; i < size(); ++i) {
    off[i] = acc;
    acc += arity_[i];
  }
  off[size()] = acc;
  return off;
}

void append_text(std::string& out, const ModuleString& s) {
  const double* p = s.params().data();
  auto sym = s.symbols();
  auto ar = s.arities();
  for (size_t i = 0; i < sym.size(); ++i) {
    out += sym[i];
    if (ar[i]) {
      out += '(';
      for (uint8_t k = 0; k < ar[i]; ++k) {
        if (k) out += ',';
        append_double(out, *p++);
      }
      out += ')';
    }
  }
}

std::string to_text(const ModuleString& s) {
  std::string out;
  out.reserve(s.size() + s.param_count() * 6);
  append_text(out, s);
  return out;
}

bool is_module_symbol(char c) {
  if ((c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z')) return true;
  switch (c) {
    case '+': case '-': case '&': case '^': case '/': case '\\': case '|': case '!':
    case '$': case '%': case '~': case '[': case ']': case '\'': case '{': case '}': case '.':
      return true;
    default:
      return false;
  }
}

ModuleString parse_module_text(std::string_view text, const std::string& name) {
  ModuleString s;
  std::vector<double> params;
  size_t i = 0;
  auto fail = [&](size_t col, const std::string& msg) -> void {
    throw InputError(SourceLoc{name, 1, static_cast<int>(col) + 1}, msg);
  };
  while (i < text.size()) {
    char c = text[i];
    if (c == ' ' || c == '\n' || c == '\t' || c == '\r') { ++i; continue; }
    if (!is_module_symbol(c)) fail(i, std::string("'") + c + "' is not a module symbol");
    size_t sym_at = i++;
    params.clear();
    if (i < text.size() && text[i] == '(') {
      ++i;
      while (true) {
        size_t start = i;
        while (i < text.size() && text[i] != ',' && text[i] != ')') ++i;
        if (i >= text.size()) fail(sym_at, "unclosed '(' of module '" + std::string(1, c) + "'");
        auto v = parse_double(trim(text.substr(start, i - start)));
        if (!v) fail(start, "expected a number in the parameters of '" + std::string(1, c) + "'");
        params.push_back(*v);
        if (params.size() > kMaxModuleParams)
          fail(start, "more than " + std::to_string(kMaxModuleParams) + " parameters");
        if (text[i++] == ')') break;
      }
    }
    s.push(c, params);
  }
  return s;
}

bool is_module_binary(std::string_view bytes) { return bin::has_magic(bytes, kModuleStringMagic); }

std::string encode_module_binary(const ModuleString& s) {
  bin::Writer w;
  w.reserve(64 + s.size() * 2 + s.param_count() * 8);
  bin::write_header(w, std::string_view(kModuleStringMagic, 8), kModuleStringVersion);
  w.u64(s.size());
  w.u64(s.param_count());
  w.raw(s.symbols().data(), s.size());
  w.raw(s.arities().data(), s.size());
  w.raw(s.params().data(), s.param_count() * sizeof(double));
  bin::append_checksum(w);
  return w.take();
}

ModuleString decode_module_binary(std::string_view bytes, const std::string& name) {
  bin::Reader head(bytes, name);
  bin::read_header(head, std::string_view(kModuleStringMagic, 8), "module string",
                   kModuleStringVersion);
  std::string_view payload = bin::verify_checksum(bytes, name);
  bin::Reader r(payload, name);
  bin::read_header(r, std::string_view(kModuleStringMagic, 8), "module string",
                   kModuleStringVersion);
  uint64_t n = r.u64(), np = r.u64();
  if (n > r.remaining() / 2 || np > r.remaining() / 8)
    r.fail("counts (" + std::to_string(n) + " modules, " + std::to_string(np) +
           " parameters) do not fit the file size");
  ModuleString s;
  auto& sym = s.mutable_symbols();
  auto& ar = s.mutable_arities();
  auto& par = s.mutable_params();
  sym.resize(n);
  ar.resize(n);
  par.resize(np);
  r.raw(sym.data(), n);
  r.raw(ar.data(), n);
  r.raw(par.data(), np * sizeof(double));
  if (r.remaining() != 0) r.fail("unexpected bytes after the parameters");
  uint64_t total = 0;
  for (size_t i = 0; i < n; ++i) {
    if (!is_module_symbol(sym[i]))
      r.fail("module " + std::to_string(i) + " has an invalid symbol byte " +
             std::to_string(static_cast<unsigned char>(sym[i])));
    total += ar[i];
  }
  if (total != np)
    r.fail("arities add up to " + std::to_string(total) + " parameters but the header says " +
           std::to_string(np));
  return s;
}

void write_module_file(const std::filesystem::path& path, const ModuleString& s,
                       ModuleFormat f) {
  if (f == ModuleFormat::kBinary) {
    write_file_atomic(path, encode_module_binary(s));
  } else {
    std::string t = to_text(s);
    t += '\n';
    write_file_atomic(path, t);
  }
}

ModuleString read_module_file(const std::filesystem::path& path) {
  std::string bytes = read_file(path);
  if (is_module_binary(bytes)) return decode_module_binary(bytes, path.string());
  // Empty or a proper prefix of the magic: a truncated binary file (text always ends in '\n').
  if (std::string_view(kModuleStringMagic, 8).starts_with(bytes))
    throw InputError(SourceLoc{path.string(), 0, 0},
                     "truncated: " + std::to_string(bytes.size()) + " byte(s)");
  return parse_module_text(bytes, path.string());
}

}  // namespace sylva
