// Checked decoding of LCM messages.
//
// LCM 1.3's generated decode() resizes arrays to the length a message claims before it checks
// that the bytes are there, computes an array's byte count in an int, and takes a string's
// length of zero or less as a huge one: one packet with a negative or huge length crashes the
// receiver, or allocates gigabytes. wire::check walks a message's bytes against its type's
// definition (messages/*.lcm, compiled in) first: the fingerprint, every array length
// non-negative and within the bytes left, every string at least its terminating NUL and ending
// in it, nothing left over. Only a message that passes is decoded. No allocation, no exceptions.
#pragma once

#include <cstdint>
#include <string>

namespace chore::wire {

// Whether buf[0, len) is exactly one well-formed message of the LCM type type_name (as the
// generated T::getTypeName() names it) whose fingerprint is hash (T::getHash()). On false, why
// (when given) says what is wrong and at which byte. An unknown type name is false.
bool check(const char* type_name, int64_t hash, const void* buf, int64_t len, std::string* why = nullptr);

// check, then T's generated decode: true when m holds the message.
template <class T>
bool decode(T& m, const void* buf, int64_t len, std::string* why = nullptr) {
  if (!check(T::getTypeName(), T::getHash(), buf, len, why)) return false;
  return m.decode(buf, 0, static_cast<int>(len)) == static_cast<int>(len);
}

// The LCM type names chore's messages define (for tests and tools).
const char* const* typeNames(int* n);

}  // namespace chore::wire
