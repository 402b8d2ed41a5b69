/*
 * An OpenJAUS 3.3 OCU component (ojCmpt) that drives ipd through its own node manager, as an OCU built
 * on OpenJAUS would: nothing here knows where ipd is. It looks the Primitive Driver (33) and the IPD
 * (99) up in the node manager's system tree, takes control of both, opens a service connection for
 * Report Global Pose at 5 Hz, sends Set Behavior 1 (ascend) and polls Query Behavior 1 until the
 * behaviour ends, then prints what it saw. One line per fact on stdout, "KEY value ...", for the test.
 * Then it waits for a line on stdin; "shutdown" sends Shutdown to the IPD (the node leaves the system).
 *
 * Usage: ocu RISE_IN RUN_IN STEPS HEADING_DEG TIMEOUT_S
 * Built by tests/openjaus/conftest.py against libopenJaus.a and libjaus.a.
 */
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <jaus.h>
#include "nodeManagerInterface/nodeManagerInterface.h"
#include "componentLibrary/ojCmpt.h"
#include "utils/timeLib.h"

#define IPD_COMPONENT 99
#define SET_BEHAVIOR_1 0x1FF2     /* thesis table 3-1: Set Behavior X = 0x1FF1 + X */
#define QUERY_BEHAVIOR_1 0x3FF2
#define REPORT_BEHAVIOR_1 0x5FF2
#define OCU_AUTHORITY 6

static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER;
static int control_response[256];
static int poses = 0;
static double first_pose_s = 0, last_pose_s = 0;
static int behavior_pv = -1;
static unsigned int behavior_steps = 0;
static int behavior_reports = 0;

static unsigned int u32(const unsigned char *p) { return p[0] | p[1] << 8 | p[2] << 16 | (unsigned int)p[3] << 24; }

static void on_message(OjCmpt cmpt, JausMessage message)
{
	pthread_mutex_lock(&lock);
	switch (message->commandCode)
	{
		case JAUS_CONFIRM_COMPONENT_CONTROL:
		{
			ConfirmComponentControlMessage confirm = confirmComponentControlMessageFromJausMessage(message);
			if (confirm)
			{
				control_response[message->source->component] = confirm->responseCode;
				confirmComponentControlMessageDestroy(confirm);
			}
			break;
		}
		case JAUS_REJECT_COMPONENT_CONTROL:
			control_response[message->source->component] = 100;
			break;
		case JAUS_REPORT_GLOBAL_POSE:
			if (poses == 0) first_pose_s = ojGetTimeSec();
			last_pose_s = ojGetTimeSec();
			poses++;
			break;
		case REPORT_BEHAVIOR_1:
			if (message->dataSize >= 2)
			{
				int pv = message->data[0] | message->data[1] << 8;
				behavior_pv = pv;
				behavior_reports++;
				if (pv & 0x8)
				{
					/* parameters 1-4 are unsigned integers, present in order by PV bits 0-3 */
					int offset = 2;
					for (int bit = 0; bit < 3; bit++) if (pv & (1 << bit)) offset += 4;
					if ((unsigned)offset + 4 <= message->dataSize) behavior_steps = u32(message->data + offset);
				}
			}
			break;
		default:
			pthread_mutex_unlock(&lock);
			ojCmptDefaultMessageProcessor(cmpt, message); /* service connections, control, ... */
			return;
	}
	pthread_mutex_unlock(&lock);
}

static int lookup(OjCmpt cmpt, int component, JausAddress out, double timeout_s)
{
	double until = ojGetTimeSec() + timeout_s;
	while (ojGetTimeSec() < until)
	{
		out->subsystem = JAUS_ADDRESS_WILDCARD_OCTET;
		out->node = JAUS_ADDRESS_WILDCARD_OCTET;
		out->component = component;
		out->instance = JAUS_ADDRESS_WILDCARD_OCTET;
		if (ojCmptLookupAddress(cmpt, out)) return 1;
		ojSleepMsec(200);
	}
	return 0;
}

static void send_data(OjCmpt cmpt, JausAddress to, unsigned short code, const unsigned char *data, unsigned int size)
{
	JausMessage message = jausMessageCreate();
	message->commandCode = code;
	jausAddressCopy(message->destination, to);
	message->dataSize = size;
	message->data = (unsigned char *)malloc(size ? size : 1);
	memcpy(message->data, data, size);
	ojCmptSendMessage(cmpt, message);
	jausMessageDestroy(message);
}

static void request_control(OjCmpt cmpt, JausAddress to)
{
	RequestComponentControlMessage request = requestComponentControlMessageCreate();
	JausMessage message;
	jausAddressCopy(request->destination, to);
	request->authorityCode = OCU_AUTHORITY;
	message = requestComponentControlMessageToJausMessage(request);
	ojCmptSendMessage(cmpt, message);
	jausMessageDestroy(message);
	requestComponentControlMessageDestroy(request);
}

static void put_u32(unsigned char *p, unsigned int v) { p[0] = v; p[1] = v >> 8; p[2] = v >> 16; p[3] = v >> 24; }

int main(int argc, char **argv)
{
	if (argc != 6)
	{
		fprintf(stderr, "usage: ocu RISE_IN RUN_IN STEPS HEADING_DEG TIMEOUT_S\n");
		return 2;
	}
	unsigned int rise = atoi(argv[1]), run = atoi(argv[2]), steps = atoi(argv[3]);
	float heading = (float)atof(argv[4]);
	double timeout_s = atof(argv[5]);
	setvbuf(stdout, NULL, _IOLBF, 0);

	OjCmpt cmpt = ojCmptCreate("ipd test OCU", JAUS_SUBSYSTEM_COMMANDER, 20.0);
	if (!cmpt)
	{
		printf("ERROR no node manager\n");
		return 1;
	}
	ojCmptSetAuthority(cmpt, OCU_AUTHORITY);
	ojCmptSetMessageProcessorCallback(cmpt, on_message);
	ojCmptSetState(cmpt, JAUS_READY_STATE);
	ojCmptRun(cmpt);
	JausAddress me = ojCmptGetAddress(cmpt);
	printf("OCU %d.%d.%d.%d\n", me->subsystem, me->node, me->component, me->instance);

	JausAddress pd = jausAddressCreate(), ipd = jausAddressCreate();
	double t0 = ojGetTimeSec();
	if (!lookup(cmpt, JAUS_PRIMITIVE_DRIVER, pd, timeout_s) || !lookup(cmpt, IPD_COMPONENT, ipd, timeout_s))
	{
		printf("ERROR lookup failed\n");
		ojCmptDestroy(cmpt);
		return 1;
	}
	printf("LOOKUP 33 %d.%d.%d.%d\n", pd->subsystem, pd->node, pd->component, pd->instance);
	printf("LOOKUP 99 %d.%d.%d.%d\n", ipd->subsystem, ipd->node, ipd->component, ipd->instance);

	memset(control_response, -1, sizeof(control_response));
	for (int tries = 0; tries < 20; tries++)
	{
		pthread_mutex_lock(&lock);
		int done = control_response[33] == 0 && control_response[IPD_COMPONENT] == 0;
		pthread_mutex_unlock(&lock);
		if (done) break;
		request_control(cmpt, pd);
		request_control(cmpt, ipd);
		ojSleepMsec(500);
	}
	printf("CONTROL 33 %d\n", control_response[33]);
	printf("CONTROL 99 %d\n", control_response[IPD_COMPONENT]);

	/* Report Global Pose from the IPD, every field asked (OpenJAUS style), 5 Hz. */
	int sc = ojCmptEstablishSc(cmpt, JAUS_REPORT_GLOBAL_POSE, 0xFFFF, ipd, 5.0, 3.0, 16);
	printf("SC %d\n", sc);

	unsigned char set[2 + 4 * 3 + 4];
	set[0] = 0x17; set[1] = 0;  /* parameters 1, 2, 3 (rise, run, steps) and 5 (heading) */
	put_u32(set + 2, rise); put_u32(set + 6, run); put_u32(set + 10, steps);
	memcpy(set + 14, &heading, 4);  /* float32, little-endian like the rest of the wire */
	send_data(cmpt, ipd, SET_BEHAVIOR_1, set, sizeof(set));
	printf("SET_BEHAVIOR 1 %u %u %u %.1f\n", rise, run, steps, heading);

	unsigned char query[2] = {0xFF, 0xFF};
	int seen_running = 0, ended = 0;
	double until = ojGetTimeSec() + timeout_s;
	while (ojGetTimeSec() < until)
	{
		send_data(cmpt, ipd, QUERY_BEHAVIOR_1, query, sizeof(query));
		ojSleepMsec(250);
		pthread_mutex_lock(&lock);
		if (behavior_pv > 0) seen_running = 1;
		if (seen_running && behavior_pv == 0) ended = 1;
		pthread_mutex_unlock(&lock);
		if (ended) break;
	}
	pthread_mutex_lock(&lock);
	printf("BEHAVIOR ended=%d reports=%d steps=%u\n", ended, behavior_reports, behavior_steps);
	printf("POSES %d %.3f\n", poses, poses > 1 ? (poses - 1) / (last_pose_s - first_pose_s) : 0.0);
	pthread_mutex_unlock(&lock);
	printf("ELAPSED %.1f\n", ojGetTimeSec() - t0);
	ojCmptTerminateSc(cmpt, sc);
	char line[64] = {0};
	if (fgets(line, sizeof(line), stdin) && strncmp(line, "shutdown", 8) == 0)
	{
		ShutdownMessage shutdown = shutdownMessageCreate();
		jausAddressCopy(shutdown->destination, ipd);
		JausMessage message = shutdownMessageToJausMessage(shutdown);
		ojCmptSendMessage(cmpt, message);
		jausMessageDestroy(message);
		shutdownMessageDestroy(shutdown);
		printf("SHUTDOWN sent\n");
		ojSleepMsec(500);
	}
	ojCmptDestroy(cmpt);
	jausAddressDestroy(pd);
	jausAddressDestroy(ipd);
	jausAddressDestroy(me);
	printf("DONE\n");
	return ended ? 0 : 3;
}
