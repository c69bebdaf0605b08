#include "state_dict.h"

#include <caffe2/serialize/inline_container.h>
#include <c10/util/Half.h>

#include <cstring>
#include <filesystem>
#include <map>
#include <memory>
#include <vector>

#include "tissueguard/core/error.h"

namespace tissueguard::policy::detail {

namespace {

struct Obj;
using Ptr = std::shared_ptr<Obj>;

struct Obj {
  enum class Kind { kNone, kInt, kFloat, kBool, kStr, kTuple, kList, kDict, kGlobal, kStorage, kTensor, kMark };
  Kind kind{Kind::kNone};
  long i{0};
  double f{0};
  std::string s, s2;  // str; global module/name; storage key/dtype
  std::vector<Ptr> items;
  std::vector<std::pair<Ptr, Ptr>> dict;
  // tensor
  Ptr storage;
  long offset{0};
  std::vector<long> size, stride;
};

Ptr make(Obj::Kind k) {
  auto p = std::make_shared<Obj>();
  p->kind = k;
  return p;
}

class Unpickler {
 public:
  Unpickler(const std::vector<char>& data, std::string where) : d_(data), where_(std::move(where)) {}

  Ptr run() {
    for (;;) {
      const unsigned char op = u8();
      switch (op) {
        case 0x80: u8(); break;  // PROTO
        case 0x95: pos_ += 8; break;  // FRAME
        case '}': push(make(Obj::Kind::kDict)); break;
        case ']': push(make(Obj::Kind::kList)); break;
        case ')': push(make(Obj::Kind::kTuple)); break;
        case '(': push(make(Obj::Kind::kMark)); break;
        case 'N': push(make(Obj::Kind::kNone)); break;
        case 0x88: case 0x89: {
          auto b = make(Obj::Kind::kBool);
          b->i = op == 0x88;
          push(b);
          break;
        }
        case 'c': {
          auto g = make(Obj::Kind::kGlobal);
          g->s = line();
          g->s2 = line();
          push(g);
          break;
        }
        case 'X': case 'T': push(str(u32())); break;
        case 0x8c: case 'U': push(str(u8())); break;
        case 'K': push(integer(u8())); break;
        case 'M': push(integer(u16())); break;
        case 'J': push(integer(static_cast<std::int32_t>(u32()))); break;
        case 0x8a: {
          const int n = u8();
          long v = 0;
          for (int k = 0; k < n; ++k) v |= static_cast<long>(u8()) << (8 * k);
          if (n > 0 && n < 8 && (v >> (8 * n - 1)) & 1) v -= 1L << (8 * n);
          push(integer(v));
          break;
        }
        case 'G': {
          unsigned char b[8];
          for (int k = 0; k < 8; ++k) b[7 - k] = u8();
          auto f = make(Obj::Kind::kFloat);
          std::memcpy(&f->f, b, 8);
          push(f);
          break;
        }
        case 'q': memo_[u8()] = top(); break;
        case 'r': memo_[u32()] = top(); break;
        case 'h': push(memo(u8())); break;
        case 'j': push(memo(u32())); break;
        case 't': {
          auto t = make(Obj::Kind::kTuple);
          t->items = pop_mark();
          push(t);
          break;
        }
        case 0x85: case 0x86: case 0x87: {
          const int n = op - 0x84;
          auto t = make(Obj::Kind::kTuple);
          t->items.resize(static_cast<std::size_t>(n));
          for (int k = n - 1; k >= 0; --k) t->items[static_cast<std::size_t>(k)] = pop();
          push(t);
          break;
        }
        case 's': {
          Ptr v = pop(), k = pop();
          dict_of(top())->dict.emplace_back(k, v);
          break;
        }
        case 'u': {
          auto kv = pop_mark();
          Ptr d = dict_of(top());
          for (std::size_t k = 0; k + 1 < kv.size(); k += 2) d->dict.emplace_back(kv[k], kv[k + 1]);
          break;
        }
        case 'a': {
          Ptr v = pop();
          top()->items.push_back(v);
          break;
        }
        case 'e': {
          auto v = pop_mark();
          for (auto& x : v) top()->items.push_back(x);
          break;
        }
        case 'b': pop(); break;  // BUILD: state (e.g. a state dict's _metadata) is not needed
        case 'Q': push(persistent(pop())); break;
        case 'R': {
          Ptr args = pop(), fn = pop();
          push(reduce(fn, args));
          break;
        }
        case '.': return pop();
        default:
          fail("unsupported pickle opcode 0x" + hex(op) + " at byte " + std::to_string(pos_ - 1));
      }
    }
  }

 private:
  [[noreturn]] void fail(const std::string& why) const { throw ModelError(where_ + ": " + why); }
  static std::string hex(unsigned v) {
    const char* h = "0123456789abcdef";
    return {h[(v >> 4) & 15], h[v & 15]};
  }
  unsigned char u8() {
    if (pos_ >= d_.size()) fail("pickle data ends early");
    return static_cast<unsigned char>(d_[pos_++]);
  }
  unsigned u16() { return u8() | (u8() << 8); }
  std::uint32_t u32() {
    std::uint32_t v = 0;
    for (int k = 0; k < 4; ++k) v |= static_cast<std::uint32_t>(u8()) << (8 * k);
    return v;
  }
  std::string line() {
    std::string s;
    for (char c; (c = static_cast<char>(u8())) != '\n';) s += c;
    return s;
  }
  Ptr str(std::size_t n) {
    if (n > d_.size() - pos_) fail("pickle string runs past the end");
    auto p = make(Obj::Kind::kStr);
    p->s.assign(d_.data() + pos_, n);
    pos_ += n;
    return p;
  }
  static Ptr integer(long v) {
    auto p = make(Obj::Kind::kInt);
    p->i = v;
    return p;
  }
  void push(Ptr p) { stack_.push_back(std::move(p)); }
  Ptr top() {
    if (stack_.empty()) fail("pickle stack underflow");
    return stack_.back();
  }
  Ptr pop() {
    Ptr p = top();
    stack_.pop_back();
    return p;
  }
  Ptr memo(std::uint32_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) fail("pickle memo entry " + std::to_string(k) + " missing");
    return it->second;
  }
  std::vector<Ptr> pop_mark() {
    std::vector<Ptr> out;
    for (;;) {
      Ptr p = pop();
      if (p->kind == Obj::Kind::kMark) break;
      out.push_back(p);
    }
    return {out.rbegin(), out.rend()};
  }
  Ptr dict_of(const Ptr& p) {
    if (p->kind != Obj::Kind::kDict) fail("SETITEM on something that is not a dict");
    return p;
  }
  Ptr persistent(const Ptr& pid) {
    // ('storage', <class torch.FloatStorage>, key, location, numel)
    if (pid->kind != Obj::Kind::kTuple || pid->items.size() < 5 || pid->items[0]->s != "storage")
      fail("unexpected persistent id (not a tensor storage)");
    auto st = make(Obj::Kind::kStorage);
    st->s2 = pid->items[1]->s2;  // FloatStorage, DoubleStorage, HalfStorage
    st->s = pid->items[2]->s;    // record key
    st->i = pid->items[4]->i;    // elements
    return st;
  }
  static std::vector<long> ints(const Ptr& t) {
    std::vector<long> v;
    for (const auto& x : t->items) v.push_back(x->i);
    return v;
  }
  Ptr reduce(const Ptr& fn, const Ptr& args) {
    if (fn->kind != Obj::Kind::kGlobal) fail("REDUCE of something that is not a global");
    const std::string name = fn->s + "." + fn->s2;
    if (name == "collections.OrderedDict") return make(Obj::Kind::kDict);
    if (name == "torch._utils._rebuild_tensor_v2") {
      if (args->items.size() < 4 || args->items[0]->kind != Obj::Kind::kStorage) fail("malformed tensor record");
      auto t = make(Obj::Kind::kTensor);
      t->storage = args->items[0];
      t->offset = args->items[1]->i;
      t->size = ints(args->items[2]);
      t->stride = ints(args->items[3]);
      return t;
    }
    if (name == "torch._utils._rebuild_parameter") return args->items.at(0);
    fail("unsupported object " + name + " in the state dict");
  }

  const std::vector<char>& d_;
  std::string where_;
  std::size_t pos_{0};
  std::vector<Ptr> stack_;
  std::map<std::uint32_t, Ptr> memo_;
};

}  // namespace

TensorMap read_state_dict_file(const std::string& path) {
  if (!std::filesystem::exists(path)) throw ModelError(path + ": file not found");
  std::unique_ptr<caffe2::serialize::PyTorchStreamReader> reader;
  std::vector<char> pickle;
  try {
    reader = std::make_unique<caffe2::serialize::PyTorchStreamReader>(path);
    if (!reader->hasRecord("data.pkl")) throw ModelError(path + ": no data.pkl (not a torch.save file)");
    auto rec = reader->getRecord("data.pkl");
    const char* p = static_cast<const char*>(std::get<0>(rec).get());
    pickle.assign(p, p + std::get<1>(rec));
  } catch (const c10::Error& e) {
    throw ModelError(path + ": not a readable torch.save zip archive (legacy format? re-save with torch >= 1.6): " +
                     e.what_without_backtrace());
  }
  Ptr root = Unpickler(pickle, path).run();
  if (root->kind != Obj::Kind::kDict) throw ModelError(path + ": top level is not a dict (save model.state_dict())");
  TensorMap out;
  for (const auto& [k, v] : root->dict) {
    if (k->kind != Obj::Kind::kStr) throw ModelError(path + ": a key is not a string");
    if (v->kind != Obj::Kind::kTensor) throw ModelError(path + ": entry '" + k->s + "' is not a tensor");
    const std::string record = "data/" + v->storage->s;
    std::vector<char> bytes;
    try {
      auto rec = reader->getRecord(record);
      const char* p = static_cast<const char*>(std::get<0>(rec).get());
      bytes.assign(p, p + std::get<1>(rec));
    } catch (const c10::Error& e) {
      throw ModelError(path + ": storage of '" + k->s + "' missing (" + record + ")");
    }
    const std::string& dtype = v->storage->s2;
    const std::size_t elem = dtype == "FloatStorage" ? 4 : dtype == "DoubleStorage" ? 8 : dtype == "HalfStorage" ? 2 : 0;
    if (elem == 0) throw ModelError(path + ": tensor '" + k->s + "' has unsupported type " + dtype);
    StoredTensor t;
    t.shape = v->size;
    long n = 1;
    for (long d : t.shape) n *= d;
    t.data.resize(static_cast<std::size_t>(n));
    // Walk the strides so that non-contiguous saves (e.g. a transposed view) read right.
    std::vector<long> idx(t.shape.size(), 0);
    for (long e = 0; e < n; ++e) {
      long src = v->offset;
      for (std::size_t d = 0; d < idx.size(); ++d) src += idx[d] * v->stride[d];
      if (src < 0 || static_cast<std::size_t>(src + 1) * elem > bytes.size())
        throw ModelError(path + ": tensor '" + k->s + "' reaches past its storage");
      const char* p = bytes.data() + static_cast<std::size_t>(src) * elem;
      float val;
      if (elem == 4) {
        std::memcpy(&val, p, 4);
      } else if (elem == 8) {
        double dv;
        std::memcpy(&dv, p, 8);
        val = static_cast<float>(dv);
      } else {
        c10::Half h;
        std::memcpy(&h, p, 2);
        val = static_cast<float>(h);
      }
      t.data[static_cast<std::size_t>(e)] = val;
      for (long d = static_cast<long>(idx.size()) - 1; d >= 0; --d) {
        if (++idx[static_cast<std::size_t>(d)] < t.shape[static_cast<std::size_t>(d)]) break;
        idx[static_cast<std::size_t>(d)] = 0;
      }
    }
    out[k->s] = std::move(t);
  }
  return out;
}

}  // namespace tissueguard::policy::detail
