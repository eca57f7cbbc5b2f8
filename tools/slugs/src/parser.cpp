#include "parser.hpp"

#include <cstdio>

#include <cctype>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <sys/stat.h>

namespace {

const char *kSectionNames[S_COUNT] = {"[INPUT]", "[OUTPUT]", "[ENV_INIT]", "[SYS_INIT]",
                                      "[ENV_TRANS]", "[SYS_TRANS]", "[ENV_LIVENESS]",
                                      "[SYS_LIVENESS]"};

[[noreturn]] void fail(int line, const std::string &what) {
    throw ParseError("Error: " + what + " in line " + std::to_string(line) + ".");
}

std::vector<std::string> tokenize(const std::string &s) {
    std::vector<std::string> out;
    std::istringstream in(s);
    std::string t;
    while (in >> t) out.push_back(t);
    return out;
}

bool isNumber(const std::string &s) {
    if (s.empty()) return false;
    for (char c : s)
        if (!std::isdigit(static_cast<unsigned char>(c))) return false;
    return true;
}

// A name as it can be shown in a one-line message: control characters as \xNN.
std::string printable(const std::string &s) {
    std::string out;
    for (char c : s) {
        unsigned char u = static_cast<unsigned char>(c);
        if (u < 0x20 || u == 0x7f) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\x%02x", u);
            out += buf;
        } else {
            out += c;
        }
    }
    return out;
}

bool validName(const std::string &s) {
    if (s.empty() || isNumber(s)) return false;
    for (char c : s)  // control characters (a NUL byte, a tab, DEL) are no part of a name
        if (static_cast<unsigned char>(c) < 0x20 || c == 0x7f) return false;
    if (s.find('\'') != std::string::npos) return false;
    static const std::string reserved = "!&|^$?[]#";
    if (s.size() == 1 && reserved.find(s[0]) != std::string::npos) return false;
    if (s[0] == '[' || s[0] == '#') return false;
    return true;
}

// Is a (primed) variable allowed in a formula section?
bool allowed(Section s, bool input, bool primed) {
    switch (s) {
    case S_ENV_INIT: return input && !primed;
    case S_SYS_INIT: return !primed;
    case S_ENV_TRANS: return !primed || input;
    default: return true;
    }
}

class FormulaParser {
public:
    FormulaParser(Spec &spec, const std::vector<std::string> &toks, int line, Section sec)
        : spec_(spec), toks_(toks), line_(line), sec_(sec) {}

    int parseLine() {
        int root = parse();
        if (pos_ != toks_.size())
            fail(line_, "stray token '" + toks_[pos_] + "' after the end of the formula");
        return root;
    }

private:
    Spec &spec_;
    const std::vector<std::string> &toks_;
    size_t pos_ = 0;
    int line_;
    Section sec_;
    std::vector<std::vector<int>> buffers_;

    int add(FNode n) {
        spec_.nodes.push_back(n);
        return static_cast<int>(spec_.nodes.size()) - 1;
    }
    const std::string &next() {
        if (pos_ >= toks_.size()) fail(line_, "premature end of line (formula incomplete)");
        return toks_[pos_++];
    }
    long number(const char *what) {
        const std::string &t = next();
        if (!isNumber(t)) fail(line_, std::string("expected a number after '") + what + "', found '" + t + "'");
        if (t.size() > 9) fail(line_, std::string("number after '") + what + "' is too large");
        return std::atol(t.c_str());
    }

    // Prefix formula, parsed without recursion (an explicit stack of open operators), so
    // that no nesting depth can overflow the call stack.
    int parse() {
        struct Open {
            char op;    // '!' '&' '|' '^' or '$'
            long need;  // operands (elements for '$') still to come
            int first;  // first operand of a binary operator
        };
        std::vector<Open> open;
        for (;;) {
            const std::string &t = next();
            int value;
            if (t == "!") {
                open.push_back({'!', 1, -1});
                continue;
            }
            if (t == "&" || t == "|" || t == "^") {
                open.push_back({t[0], 2, -1});
                continue;
            }
            if (t == "$") {
                long n = number("$");
                if (n == 0) fail(line_, "memoization buffer '$ 0' is empty");
                buffers_.emplace_back();
                open.push_back({'$', n, -1});
                continue;
            }
            value = leaf(t);
            // Close every operator that this operand completes.
            for (;;) {
                if (open.empty()) return value;
                Open &o = open.back();
                if (o.op == '$') {
                    buffers_.back().push_back(value);
                    if (--o.need > 0) break;
                    buffers_.pop_back();
                    open.pop_back();
                    continue;  // the buffer's value is its last element
                }
                if (o.op == '!') {
                    value = add({'!', value, -1, -1});
                    open.pop_back();
                    continue;
                }
                if (o.need == 2) {
                    o.first = value;
                    o.need = 1;
                    break;
                }
                value = add({o.op, o.first, value, -1});
                open.pop_back();
            }
        }
    }

    int leaf(const std::string &t) {
        if (t == "0" || t == "1") return add({t[0], -1, -1, -1});
        if (t == "?") {
            long i = number("?");
            if (buffers_.empty()) fail(line_, "buffer reference '? " + std::to_string(i) + "' outside a '$' buffer");
            const auto &b = buffers_.back();
            if (i >= static_cast<long>(b.size()))
                fail(line_, "bad buffer reference '? " + std::to_string(i) + "' (only " +
                                std::to_string(b.size()) + " element(s) defined so far)");
            return b[i];
        }
        bool primed = !t.empty() && t.back() == '\'';
        std::string name = primed ? t.substr(0, t.size() - 1) : t;
        auto it = spec_.vars.byName.find(name);
        if (it == spec_.vars.byName.end()) fail(line_, "undeclared variable '" + t + "'");
        const Declared &d = spec_.vars.decls[it->second];
        if (!allowed(sec_, d.input, primed))
            fail(line_, "variable '" + t + "' is not allowed in section " + kSectionNames[sec_]);
        int v = primed ? VarManager::primedVar(it->second) : VarManager::unprimedVar(it->second);
        return add({'v', -1, -1, v});
    }
};

void parseLimitComment(const std::string &line, Spec &spec) {
    const std::string key = "Variable limits:";
    size_t p = line.find(key);
    if (p == std::string::npos) return;
    std::string rest = line.substr(p + key.size());
    std::string compact;
    for (char c : rest)
        if (!std::isspace(static_cast<unsigned char>(c))) compact += c;
    size_t a = compact.find("<=");
    size_t b = compact.rfind("<=");
    if (a == std::string::npos || b == a) return;
    std::string lo = compact.substr(0, a), name = compact.substr(a + 2, b - a - 2), hi = compact.substr(b + 2);
    if (!name.empty() && name.back() == '\'') name.pop_back();
    char *e1 = nullptr, *e2 = nullptr;
    long l = std::strtol(lo.c_str(), &e1, 10), h = std::strtol(hi.c_str(), &e2, 10);
    if (lo.empty() || hi.empty() || *e1 || *e2 || name.empty()) return;
    for (const auto &r : spec.limits)
        if (r.name == name) return;
    spec.limits.push_back({name, l, h});
}

}  // namespace

// `name@0.lo.hi` (bit 0 of a structured integer variable): lo must not exceed hi.
void checkIntegerDeclaration(const std::string &name, int line) {
    size_t at = name.find("@0.");
    if (at == std::string::npos) return;
    std::string rest = name.substr(at + 3);
    size_t dot = rest.find('.');
    if (dot == std::string::npos)
        fail(line, "malformed integer variable '" + name + "': bit 0 is named NAME@0.MIN.MAX "
                   "with integer MIN and MAX");
    std::string lo = rest.substr(0, dot), hi = rest.substr(dot + 1);
    auto integer = [](const std::string &x) {
        size_t k = (!x.empty() && x[0] == '-') ? 1 : 0;
        return x.size() > k && x.size() < 18 && isNumber(x.substr(k));
    };
    if (!integer(lo) || !integer(hi))
        fail(line, "malformed integer variable '" + name + "': bit 0 is named NAME@0.MIN.MAX "
                   "with integer MIN and MAX");
    if (std::atoll(lo.c_str()) > std::atoll(hi.c_str()))
        fail(line, "integer variable '" + name + "' has minimum " + lo + " above its maximum " + hi);
}

Spec parseSlugsin(const std::string &path) {
    struct stat st;
    if (::stat(path.c_str(), &st) != 0) throw ParseError("Error: cannot open input file '" + path + "'.");
    if (S_ISDIR(st.st_mode)) throw ParseError("Error: input '" + path + "' is a directory, not a .slugsin file.");
    // A FIFO would block the open until a writer comes, a device never ends: regular files only.
    if (S_ISFIFO(st.st_mode)) throw ParseError("Error: input '" + path + "' is a named pipe (FIFO), not a regular file.");
    if (!S_ISREG(st.st_mode)) throw ParseError("Error: input '" + path + "' is a device or special file, not a regular file.");
    std::ifstream in(path, std::ios::binary);
    if (!in) throw ParseError("Error: cannot open input file '" + path + "'.");
    Spec spec;
    Section sec = S_NONE;
    std::string raw;
    int line = 0;
    bool seen[S_COUNT] = {};
    bool anyContent = false;
    bool lastComment = false, lastNewline = true;
    while (std::getline(in, raw)) {
        ++line;
        lastNewline = !in.eof();
        if (!raw.empty() && raw.back() == '\r') raw.pop_back();
        size_t s = raw.find_first_not_of(" \t");
        if (s == std::string::npos) {
            lastComment = false;
            continue;
        }
        if (raw[s] == '#') {
            lastComment = true;
            parseLimitComment(raw, spec);
            continue;
        }
        lastComment = false;
        anyContent = true;
        std::vector<std::string> toks = tokenize(raw);
        if (toks[0][0] == '[') {
            int found = -1;
            for (int i = 0; i < S_COUNT; ++i)
                if (toks[0] == kSectionNames[i]) found = i;
            if (found < 0) fail(line, "unknown section '" + toks[0] + "'");
            if (toks.size() > 1) fail(line, "stray token '" + toks[1] + "' after the section name");
            sec = static_cast<Section>(found);
            seen[found] = true;
            continue;
        }
        if (sec == S_NONE) fail(line, "text '" + toks[0] + "' outside of any section");
        if (sec == S_INPUT || sec == S_OUTPUT) {
            if (toks.size() > 1) fail(line, "stray token '" + toks[1] + "' after the variable name");
            const std::string &name = toks[0];
            if (!validName(name)) fail(line, "invalid variable name '" + printable(name) + "'");
            checkIntegerDeclaration(name, line);
            auto it = spec.vars.byName.find(name);
            if (it != spec.vars.byName.end())
                fail(line, "duplicate variable '" + name + "' (first declared in line " +
                               std::to_string(spec.vars.decls[it->second].line) + ")");
            spec.vars.byName[name] = spec.vars.numPairs();
            spec.vars.decls.push_back({name, sec == S_INPUT, line});
            continue;
        }
        int first = static_cast<int>(spec.nodes.size());
        FormulaParser fp(spec, toks, line, sec);
        int root = fp.parseLine();
        spec.formulas[sec].push_back({first, root, line});
    }
    if (in.bad()) throw ParseError("Error: cannot read input file '" + path + "'.");
    if (!anyContent)
        throw ParseError("Error: input file '" + path + "' is empty (no sections, no variables).");
    // A file that stops inside a comment line, without its final newline, while sections
    // are missing was most likely cut short: refuse it rather than solve a partial spec.
    if (lastComment && !lastNewline) {
        std::string missing;
        for (int i = 0; i < S_COUNT; ++i)
            if (!seen[i]) missing += (missing.empty() ? "" : " ") + std::string(kSectionNames[i]);
        if (!missing.empty())
            fail(line, "the file ends inside a comment without a final newline and has no " + missing +
                           " section (cut short?)");
    }
    return spec;
}

// Bottom-up, one BDD operation per DAG node, with one shortcut: `| & v H & ! v L` (the
// if-then-else of a BDD node as a compiler writes it, DESIGN section 4) is one bdd_ite when
// its inner nodes have no other parent, instead of two conjunctions, a negation and a
// disjunction (a constant-time step when v lies above H and L in the order).
BF Spec::build(const Formula &f) const {
    const int n0 = f.first, size = f.root - f.first + 1;
    std::vector<int> parents(size, 0);
    for (int i = n0; i <= f.root; ++i) {
        const FNode &n = nodes[i];
        if (n.a >= n0) ++parents[n.a - n0];
        if (n.b >= n0) ++parents[n.b - n0];
    }
    auto isVar = [&](int i) { return nodes[i].op == 'v'; };
    // ite[i] = {v node, H node, L node} when node i is a fusable if-then-else.
    std::vector<char> skip(size, 0), fused(size, 0);
    for (int i = n0; i <= f.root; ++i) {
        const FNode &n = nodes[i];
        if (n.op != '|') continue;
        const FNode &a = nodes[n.a], &b = nodes[n.b];
        if (a.op != '&' || b.op != '&' || !isVar(a.a) || nodes[b.a].op != '!' || !isVar(nodes[b.a].a))
            continue;
        if (nodes[a.a].var != nodes[nodes[b.a].a].var) continue;
        if (parents[n.a - n0] != 1 || parents[n.b - n0] != 1 || parents[b.a - n0] != 1) continue;
        fused[i - n0] = 1;
        skip[n.a - n0] = skip[n.b - n0] = skip[b.a - n0] = 1;
    }
    // A node's BDD is released once its last parent is built, so that only the frontier
    // of the DAG stays referenced (garbage collections can then free the rest).
    std::vector<BF> memo(size);
    auto use = [&](int child) -> const BF & { return memo[child - n0]; };
    auto done = [&](int child) {
        if (child >= n0 && --parents[child - n0] == 0) memo[child - n0] = BF();
    };
    for (int i = n0; i <= f.root; ++i) {
        if (skip[i - n0]) continue;
        const FNode &n = nodes[i];
        BF r;
        if (fused[i - n0]) {
            const FNode &a = nodes[n.a], &b = nodes[n.b];
            r = BF(bdd_ite(bdd_ithvar(nodes[a.a].var), use(a.b).raw(), use(b.b).raw()));
            done(a.b);
            done(b.b);
            memo[i - n0] = r;
            continue;
        }
        switch (n.op) {
        case '0': r = BF::f(); break;
        case '1': r = BF::t(); break;
        case 'v': r = BF::var(n.var); break;
        case '!': r = !memo[n.a - n0]; break;
        case '&': r = memo[n.a - n0] & memo[n.b - n0]; break;
        case '|': r = memo[n.a - n0] | memo[n.b - n0]; break;
        default: r = memo[n.a - n0] ^ memo[n.b - n0]; break;
        }
        if (n.a >= 0) done(n.a);
        if (n.b >= 0) done(n.b);
        memo[i - n0] = r;
    }
    return memo.back();
}

BF Spec::conjunction(Section s) const {
    BF r = BF::t();
    for (const auto &f : formulas[s]) {
        bddSafePoint();
        r &= build(f);
    }
    return r;
}
