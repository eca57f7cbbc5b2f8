// Output files: every path checked before the solve starts (a typo costs no solve), none the
// same file as the input or as another output, regular files written to a temporary file
// beside the target and renamed into place (a failed or interrupted write leaves the old file,
// never half of a new one), and every write checked (a full disk or a closed standard output
// is an error, exit 1, not a silent "realizable").
#include "features.hpp"

#include <cerrno>
#include <cstring>
#include <fcntl.h>
#include <stdexcept>
#include <sys/stat.h>
#include <unistd.h>

namespace {

bool isStdout(const std::string &path) { return path.empty() || path == "-"; }

std::string parentOf(const std::string &path) {
    auto slash = path.find_last_of('/');
    if (slash == std::string::npos) return ".";
    return slash == 0 ? "/" : path.substr(0, slash);
}

[[noreturn]] void fail(const std::string &msg) { throw std::runtime_error("Error: " + msg); }

}  // namespace

void checkOutputs(const Options &opt) {
    struct Out { std::string path, what; };
    std::vector<Out> outs;
    if (!opt.winningRegionFile.empty()) outs.push_back({opt.winningRegionFile, "--winning-region"});
    if (!opt.symbolicStrategyFile.empty()) outs.push_back({opt.symbolicStrategyFile, "--symbolicStrategy"});
    if (!isStdout(opt.outputFile)) outs.push_back({opt.outputFile, "the output file"});
    bool toStdout = opt.jsonSummary || ((opt.explicitStrategy || opt.counterStrategy) && isStdout(opt.outputFile));
    if (fcntl(STDOUT_FILENO, F_GETFD) == -1) {
        if (toStdout) fail("standard output is closed, but the results go there");
        // Keep descriptor 1 taken, so that no output file opened later becomes "stdout".
        int fd = open("/dev/null", O_WRONLY);
        if (fd >= 0 && fd != STDOUT_FILENO) { dup2(fd, STDOUT_FILENO); close(fd); }
    }
    struct stat in{};
    bool haveIn = stat(opt.input.c_str(), &in) == 0;
    std::vector<struct stat> seen;
    for (const Out &o : outs) {
        struct stat st{};
        if (stat(o.path.c_str(), &st) == 0) {
            if (S_ISDIR(st.st_mode)) fail(o.what + " '" + o.path + "' is a folder");
            if (haveIn && st.st_dev == in.st_dev && st.st_ino == in.st_ino)
                fail(o.what + " '" + o.path + "' is the input file; it would be overwritten");
            for (const struct stat &s : seen)
                if (s.st_dev == st.st_dev && s.st_ino == st.st_ino && S_ISREG(st.st_mode))
                    fail(o.what + " '" + o.path + "' names the same file as another output");
            if (access(o.path.c_str(), W_OK) != 0)
                fail("cannot write " + o.what + " '" + o.path + "': " + std::strerror(errno));
            seen.push_back(st);
        } else {
            std::string dir = parentOf(o.path);
            struct stat ds{};
            if (stat(dir.c_str(), &ds) != 0 || !S_ISDIR(ds.st_mode))
                fail("cannot write " + o.what + " '" + o.path + "': folder '" + dir + "' does not exist");
            if (access(dir.c_str(), W_OK | X_OK) != 0)
                fail("cannot write " + o.what + " '" + o.path + "' in '" + dir + "': " + std::strerror(errno));
            for (const Out &p : outs)
                if (&p != &o && p.path == o.path)
                    fail(o.what + " '" + o.path + "' names the same file as another output");
        }
    }
}

OutputFile::OutputFile(const std::string &path) : path_(path) {
    if (isStdout(path)) {
        f_ = stdout;
        return;
    }
    struct stat st{};
    bool exists = stat(path.c_str(), &st) == 0;
    if (!exists || S_ISREG(st.st_mode)) {
        std::string tmpl = parentOf(path) + "/.slugs-out.XXXXXX";
        std::vector<char> buf(tmpl.begin(), tmpl.end());
        buf.push_back('\0');
        int fd = mkstemp(buf.data());
        if (fd < 0) fail("cannot open output file '" + path + "' for writing: " + std::strerror(errno));
        tmp_ = buf.data();
        mode_t mask = umask(0);
        umask(mask);
        fchmod(fd, exists ? (st.st_mode & 07777) : (0666 & ~mask));
        f_ = fdopen(fd, "w");
    } else {
        f_ = std::fopen(path.c_str(), "w");  // a device or a pipe: written in place
    }
    if (!f_) fail("cannot open output file '" + path + "' for writing: " + std::strerror(errno));
}

void OutputFile::commit(const std::string &what) {
    if (f_ == stdout) {
        if (std::fflush(stdout) != 0 || std::ferror(stdout))
            fail("could not write " + what + " to standard output: " + std::strerror(errno));
        return;
    }
    bool ok = std::fflush(f_) == 0 && !std::ferror(f_);
    int err = errno;
    ok = (std::fclose(f_) == 0) && ok;
    if (ok) err = errno;
    f_ = nullptr;
    if (!ok) fail("could not write " + what + " to '" + path_ + "': " + std::strerror(err));
    if (!tmp_.empty()) {
        if (std::rename(tmp_.c_str(), path_.c_str()) != 0)
            fail("could not write " + what + " to '" + path_ + "': " + std::strerror(errno));
        tmp_.clear();
    }
}

OutputFile::~OutputFile() {
    if (f_ && f_ != stdout) std::fclose(f_);
    if (!tmp_.empty()) std::remove(tmp_.c_str());
}

void checkStdout(const char *what) {
    if (std::fflush(stdout) != 0 || std::ferror(stdout))
        fail(std::string("could not write ") + what + " to standard output: " + std::strerror(errno));
}
