#pragma once
// Module strings: the output of `sylva-lsystem` and the input of `sylva-mesh`.
//
// A module is a symbol (one byte: a letter or one of + - & ^ / \ | ! $ % ~ [ ] ' { } .)
// with 0..255 real parameters. Stored structure-of-arrays so that rewriting and turtle
// interpretation stream through memory.
//
// Text form: modules concatenated, parameters in parentheses separated by commas, numbers
// shortest-round-trip, e.g. `B(0)B(3)A(2,1)[+F(0.5)]`.
// Binary form (FORMATS.md "Module string"): header "SYLVAMOD", version, producer,
// counts, symbols, arities, float64 parameters, XXH3-64 checksum.

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <new>
#include <span>
#include <string>
#include <string_view>
#include <type_traits>
#include <utility>
#include <vector>

namespace sylva {

inline constexpr char kModuleStringMagic[] = "SYLVAMOD";
// Version 1: first release.
inline constexpr uint32_t kModuleStringVersion1 = 1;
inline constexpr uint32_t kModuleStringVersion = kModuleStringVersion1;
inline constexpr size_t kMaxModuleParams = 255;

// Memory for big module arrays. Blocks of 2 MiB or more are 2 MiB-aligned and advised for
// transparent huge pages: a string is written once, so first-touch page faults are a large
// part of producing it, and a fault per 4 KiB page is slow and does not scale with threads
// (about 15 us each, serialised, on the CI's VMs with shadow paging; BENCHMARKS.md
// "L-system"). Smaller blocks come from malloc. Release with free_module_memory.
void* allocate_module_memory(size_t bytes);
void free_module_memory(void* p) noexcept;

// Allocator of ModuleString's arrays: allocate_module_memory, and resize() without a value
// leaves the new elements uninitialised instead of zeroing them. Producers that fill the
// arrays themselves (the rewriter, in parallel; the binary reader) write every element, and
// a serial zeroing pass over fresh memory would cost as much as the parallel fill after it.
template <class T>
struct ModuleArrayAllocator {
  static_assert(std::is_trivially_copyable_v<T>);
  using value_type = T;
  ModuleArrayAllocator() = default;
  template <class U>
  ModuleArrayAllocator(const ModuleArrayAllocator<U>&) noexcept {}
  T* allocate(size_t n) {
    if (n > SIZE_MAX / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(allocate_module_memory(n * sizeof(T)));
  }
  void deallocate(T* p, size_t) noexcept { free_module_memory(p); }
  template <class U>
  void construct(U* p) noexcept {  // default-initialisation: no zeroing
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(std::forward<A>(a)...);
  }
  template <class U>
  bool operator==(const ModuleArrayAllocator<U>&) const noexcept { return true; }
};
template <class T>
using ModuleArray = std::vector<T, ModuleArrayAllocator<T>>;

struct ModuleView {
  char symbol;
  std::span<const double> params;
};

class ModuleString {
 public:
  size_t size() const { return symbols_.size(); }
  bool empty() const { return symbols_.empty(); }
  size_t param_count() const { return params_.size(); }

  void push(char symbol, std::span<const double> params = {});
  void push(char symbol, std::initializer_list<double> params) {
    push(symbol, std::span<const double>(params.begin(), params.size()));
  }
  void append(const ModuleString& other);
  void clear();
  void reserve(size_t modules, size_t params);

  std::span<const char> symbols() const { return symbols_; }
  std::span<const uint8_t> arities() const { return arity_; }
  std::span<const double> params() const { return params_; }

  // Parameter offsets: offsets()[i] is the index in params() of module i's first
  // parameter; size()+1 entries. O(n); callers that walk sequentially need not use it.
  std::vector<uint64_t> offsets() const;

  // Direct access for producers that build the arrays themselves (the rewriter). Note that
  // resize(n) leaves new elements uninitialised (ModuleArrayAllocator): write them all.
  ModuleArray<char>& mutable_symbols() { return symbols_; }
  ModuleArray<uint8_t>& mutable_arities() { return arity_; }
  ModuleArray<double>& mutable_params() { return params_; }

  bool operator==(const ModuleString&) const = default;

 private:
  ModuleArray<char> symbols_;
  ModuleArray<uint8_t> arity_;
  ModuleArray<double> params_;
};

// True for the module symbols: letters and + - & ^ / \ | ! $ % ~ [ ] ' { } .
bool is_module_symbol(char c);

// Text form.
std::string to_text(const ModuleString& s);
void append_text(std::string& out, const ModuleString& s);
// Parses the text form (numbers only, no expressions). `name` is used in messages, which
// give the column of the problem. Whitespace between modules is ignored.
ModuleString parse_module_text(std::string_view text, const std::string& name);

// Binary form.
std::string encode_module_binary(const ModuleString& s);
ModuleString decode_module_binary(std::string_view bytes, const std::string& name);
bool is_module_binary(std::string_view bytes);

enum class ModuleFormat { kText, kBinary };
// Atomic write.
void write_module_file(const std::filesystem::path& path, const ModuleString& s, ModuleFormat f);
// Reads either form (detected by the magic bytes).
ModuleString read_module_file(const std::filesystem::path& path);

}  // namespace sylva
