/* A Cyclone DDS 0.10 program on the project's own IDL (types generated from idl/Example.idl by Cyclone's
 * idlc at build time): what "any DDS program on the same IDL" is for the interop tests.
 *
 *   pbd_cyclone_peer pub|sub keyed|unkeyed DOMAIN TOPIC COUNT [TIMEOUT_S]
 *
 * pub: waits for a matched reader, writes COUNT samples (keyed: pbd::msg::ExampleSample with source
 *      "cyclone"; unkeyed: pbd::msg::ExampleEvent with text "cyclone"), seq 0.., 20 ms apart, reliable.
 * sub: a reliable reader; prints one line per sample ("sample seq=N key=S") and exits 0 after COUNT.
 * Exit 1 on timeout (default 20 s), 2 on bad arguments or a DDS error. */
#include "Example.h"

#include <dds/dds.h>

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static dds_time_t now_ns(void) { return dds_time(); }

static int fail(const char* what, dds_return_t rc) {
  fprintf(stderr, "pbd_cyclone_peer: %s: %s\n", what, dds_strretcode(rc));
  return 2;
}

int main(int argc, char** argv) {
  if (argc < 6 || (strcmp(argv[1], "pub") != 0 && strcmp(argv[1], "sub") != 0) ||
      (strcmp(argv[2], "keyed") != 0 && strcmp(argv[2], "unkeyed") != 0)) {
    fprintf(stderr, "usage: pbd_cyclone_peer pub|sub keyed|unkeyed DOMAIN TOPIC COUNT [TIMEOUT_S]\n");
    return 2;
  }
  const int publish = strcmp(argv[1], "pub") == 0;
  const int keyed = strcmp(argv[2], "keyed") == 0;
  const dds_domainid_t domain = (dds_domainid_t)atoi(argv[3]);
  const char* topic_name = argv[4];
  const long count = atol(argv[5]);
  const double timeout_s = argc > 6 ? atof(argv[6]) : 20.0;
  const dds_time_t deadline = now_ns() + (dds_time_t)(timeout_s * 1e9);

  const dds_entity_t participant = dds_create_participant(domain, NULL, NULL);
  if (participant < 0) return fail("dds_create_participant", participant);
  const dds_topic_descriptor_t* desc = keyed ? &pbd_msg_ExampleSample_desc : &pbd_msg_ExampleEvent_desc;
  const dds_entity_t topic = dds_create_topic(participant, desc, topic_name, NULL, NULL);
  if (topic < 0) return fail("dds_create_topic", topic);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  int rc = 1;
  if (publish) {
    const dds_entity_t writer = dds_create_writer(participant, topic, qos, NULL);
    if (writer < 0) return fail("dds_create_writer", writer);
    dds_publication_matched_status_t st;
    do {
      dds_get_publication_matched_status(writer, &st);
      if (st.current_count > 0) break;
      dds_sleepfor(DDS_MSECS(20));
    } while (now_ns() < deadline);
    if (st.current_count == 0) {
      fprintf(stderr, "pbd_cyclone_peer: no reader of %s matched within %g s\n", topic_name, timeout_s);
    } else {
      printf("matched %d reader(s)\n", (int)st.current_count);
      fflush(stdout);
      dds_sleepfor(DDS_MSECS(200));   /* the reader's side of the match completes too */
      double values[3] = {1.5, -2.25, 0.0};
      for (long i = 0; i < count; ++i) {
        values[2] = (double)i;
        dds_return_t w;
        if (keyed) {
          pbd_msg_ExampleSample s;
          memset(&s, 0, sizeof s);
          s.schema_version = pbd_msg_ExampleSample_SCHEMA_VERSION;
          s.source = (char*)"cyclone";
          s.seq = (uint64_t)i;
          s.stamp_ns = (int64_t)now_ns();
          s.values._length = s.values._maximum = 3;
          s.values._buffer = values;
          w = dds_write(writer, &s);
        } else {
          pbd_msg_ExampleEvent e;
          memset(&e, 0, sizeof e);
          e.schema_version = pbd_msg_ExampleEvent_SCHEMA_VERSION;
          e.seq = (uint64_t)i;
          e.stamp_ns = (int64_t)now_ns();
          e.text = (char*)"cyclone";
          e.values._length = e.values._maximum = 3;
          e.values._buffer = values;
          w = dds_write(writer, &e);
        }
        if (w < 0) return fail("dds_write", w);
        dds_sleepfor(DDS_MSECS(20));
      }
      /* Reliable: wait until every matched reader has acknowledged what was written. */
      dds_wait_for_acks(writer, DDS_SECS(5));
      printf("wrote %ld sample(s)\n", count);
      rc = 0;
    }
  } else {
    const dds_entity_t reader = dds_create_reader(participant, topic, qos, NULL);
    if (reader < 0) return fail("dds_create_reader", reader);
    long got = 0;
    int matched_printed = 0;
    while (got < count && now_ns() < deadline) {
      if (!matched_printed) {
        dds_subscription_matched_status_t st;
        dds_get_subscription_matched_status(reader, &st);
        if (st.current_count > 0) {
          printf("matched %d writer(s)\n", (int)st.current_count);
          fflush(stdout);
          matched_printed = 1;
        }
      }
      void* samples[1] = {NULL};
      dds_sample_info_t info[1];
      const dds_return_t n = dds_take(reader, samples, info, 1, 1);
      if (n < 0) return fail("dds_take", n);
      if (n == 0) {
        dds_sleepfor(DDS_MSECS(5));
        continue;
      }
      if (info[0].valid_data) {
        if (keyed) {
          const pbd_msg_ExampleSample* s = (const pbd_msg_ExampleSample*)samples[0];
          printf("sample seq=%llu key=%s values=%u version=%u\n", (unsigned long long)s->seq, s->source,
                 (unsigned)s->values._length, (unsigned)s->schema_version);
        } else {
          const pbd_msg_ExampleEvent* e = (const pbd_msg_ExampleEvent*)samples[0];
          printf("sample seq=%llu text=%s values=%u version=%u\n", (unsigned long long)e->seq, e->text,
                 (unsigned)e->values._length, (unsigned)e->schema_version);
        }
        fflush(stdout);
        ++got;
      }
      dds_return_loan(reader, samples, n);
    }
    if (got < count) fprintf(stderr, "pbd_cyclone_peer: %ld of %ld sample(s) within %g s\n", got, count, timeout_s);
    rc = got >= count ? 0 : 1;
  }
  dds_delete_qos(qos);
  dds_delete(participant);
  return rc;
}
