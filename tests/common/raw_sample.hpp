// pbd::test::to_raw: the bytes and key hash of a compiled sample, as its Fast DDS writer would send them (tests
// that write contract types through pbd::raw writers).
#pragma once

#include <pbd/raw.hpp>
#include <pbd/topic_traits.hpp>

#include <fastdds/rtps/common/SerializedPayload.h>
#include <gtest/gtest.h>

#include <cstring>

namespace pbd::test {

/// Bytes and key hash of a compiled sample, as its Fast DDS writer would send them.
template <class T>
raw::Sample to_raw(const T& msg) {
  typename TopicTraits<T>::PubSubType ps;
  raw::Sample s;
  auto* m = const_cast<T*>(&msg);
  eprosima::fastrtps::rtps::SerializedPayload_t pl(ps.getSerializedSizeProvider(m)());
  EXPECT_TRUE(ps.serialize(m, &pl));
  s.cdr.assign(pl.data, pl.data + pl.length);
  if (TopicTraits<T>::keyed) {
    eprosima::fastrtps::rtps::InstanceHandle_t h;
    EXPECT_TRUE(ps.getKey(m, &h, false));
    s.has_key = true;
    std::memcpy(s.key.data(), h.value, 16);
  }
  return s;
}

}  // namespace pbd::test
