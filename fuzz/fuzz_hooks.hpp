// Shared by the fuzzers that run real plug-in factories (config, control API): keeps a run
// off the network and out of the user's files.
//  - getaddrinfo is interposed to resolve numeric addresses only: a fuzzed host name is a
//    clean "cannot resolve host" error instead of a DNS query.
//  - HOME and XDG_DATA_HOME point into a fresh temporary folder, which the targets also give
//    as the base and data directory. (Not chdir: libFuzzer reads relative corpus paths later.)
#pragma once

#include <dlfcn.h>
#include <netdb.h>
#include <stdlib.h>
#include <unistd.h>

#include <cstdio>
#include <string>

extern "C" int getaddrinfo(const char* node, const char* service, const struct addrinfo* hints,
                           struct addrinfo** res) {
  using Fn = int (*)(const char*, const char*, const struct addrinfo*, struct addrinfo**);
  static const Fn real = reinterpret_cast<Fn>(dlsym(RTLD_NEXT, "getaddrinfo"));
  struct addrinfo h = {};
  if (hints) h = *hints;
  h.ai_flags |= AI_NUMERICHOST | AI_NUMERICSERV;
  return real(node, service, &h, res);
}

namespace mh_fuzz {

// A fresh temporary folder for this process, made the home.
inline const std::string& sandbox_dir() {
  static const std::string dir = [] {
    char tmpl[] = "/tmp/mh-fuzz-XXXXXX";
    const char* d = ::mkdtemp(tmpl);
    if (!d) {
      std::perror("mkdtemp");
      std::abort();
    }
    std::string s = d;
    ::setenv("HOME", s.c_str(), 1);
    ::setenv("XDG_DATA_HOME", (s + "/data").c_str(), 1);
    return s;
  }();
  return dir;
}

}  // namespace mh_fuzz
