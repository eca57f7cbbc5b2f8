// --json: a one-line machine-readable summary of the run on stdout.
#include "features.hpp"

#include "limits.hpp"

#include <string>

namespace {

std::string jsonString(const std::string &s) {
    std::string r = "\"";
    for (char c : s) {
        if (c == '"' || c == '\\') {
            r += '\\';
            r += c;
        } else if (static_cast<unsigned char>(c) < 0x20) {
            char buf[8];
            std::snprintf(buf, sizeof buf, "\\u%04x", c);
            r += buf;
        } else {
            r += c;
        }
    }
    return r + "\"";
}

// Unsigned integer count BDD satisfying assignments (exact below 2^53).
std::string count(double x) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.0f", x);
    return buf;
}

int findDecl(const Spec &spec, const std::string &name) {
    auto it = spec.vars.byName.find(name);
    return it == spec.vars.byName.end() ? -1 : it->second;
}

}  // namespace

BF validRange(const Spec &spec) {
    BF r = BF::t();
    for (const auto &lim : spec.limits) {
        // Bits: name@0.lo.hi, name@1, name@2, ... (least significant first).
        int d0 = findDecl(spec, lim.name + "@0." + std::to_string(lim.lo) + "." + std::to_string(lim.hi));
        if (d0 < 0) continue;
        std::vector<int> bits{VarManager::unprimedVar(d0)};
        for (int k = 1;; ++k) {
            int d = findDecl(spec, lim.name + "@" + std::to_string(k));
            if (d < 0) break;
            bits.push_back(VarManager::unprimedVar(d));
        }
        long c = lim.hi - lim.lo;  // value - lo <= c
        BF le = BF::t();           // bits[0..i] <= c[0..i]
        for (size_t i = 0; i < bits.size(); ++i) {
            BF x = BF::var(bits[i]);
            bool ci = i < 63 && ((c >> i) & 1);
            le = ci ? ((!x) | le) : ((!x) & le);
        }
        if (bits.size() < 63 && (c >> bits.size()) != 0) le = BF::t();
        r &= le;
    }
    return r;
}

void printJsonSummary(const Run &run, std::FILE *out) {
    const VarManager &vm = run.spec.vars;
    const GR1Game &g = run.game;
    BF valid = validRange(run.spec);
    double win = run.W.satCount(vm.cubeUnprimed);
    double total = BF::t().satCount(vm.cubeUnprimed);
    double winValid = (run.W & valid).satCount(vm.cubeUnprimed);
    double totalValid = valid.satCount(vm.cubeUnprimed);
    int nin = 0;
    for (const auto &d : vm.decls) nin += d.input ? 1 : 0;
    double totalSeconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - run.start).count();

    std::string s = "{";
    s += "\"realizable\": " + std::string(run.realizable ? "true" : "false");
    s += ", \"semantics\": " + jsonString(run.opt.robotics ? "robotics" : "default");
    s += ", \"file\": " + jsonString(run.opt.input);
    // Stopped by --verdictOnly: W was not computed, so neither are its counts.
    bool known = !g.stats.verdictStop;
    s += ", \"winning_states\": " + (known ? count(win) : "null");
    s += ", \"winning_all_encodings\": " + (known ? count(win) : "null");
    s += ", \"total_all_encodings\": " + count(total);
    s += ", \"winning_valid_range\": " + (known ? count(winValid) : "null");
    s += ", \"total_valid_range\": " + count(totalValid);
    s += ", \"range_limits\": " + std::to_string(run.spec.limits.size());
    s += ", \"inputs\": " + std::to_string(nin);
    s += ", \"outputs\": " + std::to_string(vm.numPairs() - nin);
    s += ", \"formula_nodes\": " + std::to_string(run.spec.nodes.size());
    s += ", \"env_liveness\": " + std::to_string(run.spec.formulas[S_ENV_LIVENESS].size());
    s += ", \"sys_liveness\": " + std::to_string(run.spec.formulas[S_SYS_LIVENESS].size());
    // Transition relations as the fixpoint used them: the shared nodes of all clusters when
    // partitioned (the monolithic relation is never built then), else the one BDD.
    long envNodes = g.opt.partitioned ? g.envRel.sharedNodes() : g.transEnv().nodeCount();
    long sysNodes = g.opt.partitioned ? g.sysRel.sharedNodes() : g.transSys().nodeCount();
    s += ", \"bdd_nodes\": {\"winning_region\": " + (known ? std::to_string(run.W.nodeCount()) : "null") +
         ", \"env_trans\": " + std::to_string(envNodes) +
         ", \"sys_trans\": " + std::to_string(sysNodes) +
         ", \"table_allocated\": " + std::to_string(bddAllocatedNodes()) + "}";
    auto sizes = [](const std::vector<int> &v) {
        std::string r = "[";
        for (size_t i = 0; i < v.size(); ++i) r += (i ? ", " : "") + std::to_string(v[i]);
        return r + "]";
    };
    auto nested = [&](const std::vector<std::vector<int>> &v) {
        std::string r = "[";
        for (size_t i = 0; i < v.size(); ++i) r += (i ? ", " : "") + sizes(v[i]);
        return r + "]";
    };
    s += ", \"partition\": {\"enabled\": " + std::string(g.opt.partitioned ? "true" : "false");
    if (g.opt.partitioned)
        s += ", \"cluster_nodes\": " + std::to_string(g.opt.clusterNodes) +
             ", \"env_cluster_nodes\": " + std::to_string(g.envRel.budget()) +
             ", \"shared_inputs\": " + std::to_string(g.envRel.sharedVariables()) +
             ", \"env_conjuncts\": " + std::to_string(g.envRel.conjuncts()) +
             ", \"sys_conjuncts\": " + std::to_string(g.sysRel.conjuncts()) +
             ", \"env_clusters\": " + sizes(g.envRel.clusterSizes()) +
             ", \"sys_clusters\": " + sizes(g.sysRel.clusterSizes()) +
             ", \"env_lines\": " + nested(g.envRel.clusterLabels()) +
             ", \"sys_lines\": " + nested(g.sysRel.clusterLabels()) +
             ", \"reclusters\": " + std::to_string(g.stats.reclusters);
    s += "}";
    char cbuf[128];
    std::snprintf(cbuf, sizeof cbuf, ", \"cox_seconds\": {\"exists_sys\": %.6f, \"forall_env\": %.6f}",
                  g.stats.sysSeconds, g.stats.envSeconds);
    s += cbuf;
    s += ", \"iterations\": {\"z\": " + std::to_string(g.stats.zRounds) +
         ", \"y\": " + std::to_string(g.stats.yIterations) +
         ", \"x\": " + std::to_string(g.stats.xIterations) + "}";
    const ReorderStats &rs = bddReorderStats();
    char rbuf[160];
    std::snprintf(rbuf, sizeof rbuf, ", \"reorder\": {\"enabled\": %s, \"count\": %d, \"seconds\": %.6f, \"capped\": %s}",
                  run.reorder ? "true" : "false", rs.count, rs.seconds, rs.capped ? "true" : "false");
    s += rbuf;
    char gbuf[96];
    std::snprintf(gbuf, sizeof gbuf, ", \"gc\": {\"count\": %d, \"seconds\": %.6f}", bddGcStats().count,
                  bddGcStats().seconds);
    s += gbuf;
    s += ", \"stopped_early\": " + std::string(g.stats.stoppedEarly ? "true" : "false");
    s += ", \"verdict_only\": " + std::string(g.opt.verdictOnly ? "true" : "false");
    s += ", \"phase_seconds\": {";
    for (size_t i = 0; i < run.phases.seconds.size(); ++i) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.6f", run.phases.seconds[i].second);
        s += (i ? ", " : "") + jsonString(run.phases.seconds[i].first) + ": " + buf;
    }
    s += "}, \"phase_cpu_seconds\": {";
    for (size_t i = 0; i < run.phases.cpu.size(); ++i) {
        char buf[64];
        std::snprintf(buf, sizeof buf, "%.6f", run.phases.cpu[i].second);
        s += (i ? ", " : "") + jsonString(run.phases.cpu[i].first) + ": " + buf;
    }
    char buf[128];
    std::snprintf(buf, sizeof buf, "}, \"seconds\": %.6f, \"cpu_seconds\": %.6f, \"peak_memory_mb\": %.1f",
                  totalSeconds, cpuSeconds(), peakRssKB() / 1024.0);
    s += buf;
    s += ", \"backend\": \"native\"}";
    std::fprintf(out, "%s\n", s.c_str());
    std::fflush(out);
}
