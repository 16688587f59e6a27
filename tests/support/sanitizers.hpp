#pragma once
// Whether this tree is a sanitizer build (./dev test-asan, test-tsan): the programs the tests
// start are built the same way as the tests themselves.

namespace coverd::testing {

#if defined(__SANITIZE_ADDRESS__)
#define COVERD_TESTING_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define COVERD_TESTING_ASAN 1
#endif
#endif
#if defined(__SANITIZE_THREAD__)
#define COVERD_TESTING_TSAN 1
#elif defined(__has_feature)
#if __has_feature(thread_sanitizer)
#define COVERD_TESTING_TSAN 1
#endif
#endif

#ifdef COVERD_TESTING_ASAN
inline constexpr bool kAddressSanitized = true;
#else
inline constexpr bool kAddressSanitized = false;
#endif
#ifdef COVERD_TESTING_TSAN
// TSan slows the instrumented code 5-15 times: what must keep pace with a clock may not.
inline constexpr bool kThreadSanitized = true;
#else
inline constexpr bool kThreadSanitized = false;
#endif
inline constexpr bool kSanitized = kAddressSanitized || kThreadSanitized;

// A bound on a process's resident memory holds only without a sanitizer: ASan keeps freed
// blocks in quarantine (256 MiB by default) and TSan maps shadow memory for what is touched.
inline bool rss_bound_holds(long grown_kib, long bound_kib) {
  return kSanitized || grown_kib < bound_kib;
}

}  // namespace coverd::testing
