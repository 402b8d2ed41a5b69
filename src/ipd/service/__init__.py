"""The controller service: the pure Controller (JAUS endpoint, behaviour supervisor,
lifecycle, authority, subscriptions), the one closed loop, the UDP node and the trace writer."""
