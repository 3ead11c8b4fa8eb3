#!/usr/bin/env bash
# Reruns every row of the attack table (bench/RESULTS.md sections 16, 26 and 30): each row's
# attack is a test in the suite; this runs them all with ctest and prints the table with the
# result of each on this build.
#   bench/attack_table.sh BUILD_DIR
set -uo pipefail
build=${1:-build}
# row | who | the test that makes the attack (a ctest name; several joined by ' ')
rows=(
  "forged TDM_CONTROL stop, unsigned or flipped|outsider|AuthBusTest.UnsignedForgedAndFlippedMessagesAreDroppedByReason"
  "replay of any captured message, or moved to another channel|outsider|AuthBusTest.ReplaysAndMovesToAnotherChannelAreDropped"
  "messages outside the clock-skew bound|outsider|AuthBusTest.MessagesOutsideTheClockSkewBoundAreDropped"
  "resend request [0, INT64_MAX], 40 copies in one control|run key|EmbeddedRun.AKeyHoldersBadValuesNeitherLatchNorFreeze EmbeddedRun.ReSendsStayWithinTheirByteBudget"
  "weights with incarnation INT64_MAX, 3e38 or NaN with a correct crc|run key|WeightsTest.ANewerIncarnationIsFollowedOnlyOnceAWholeValidVersionOfItIsIn WeightsTest.NonFiniteParams_NotApplied Policy.SetParamsRejectsWrongSizeAndNonFinite"
  "10 001 fake actor ids; a batch with incarnation INT64_MAX or a seq far ahead|actor key|EpisodeAssemblerTest.StreamsAreCappedAndAnIdleOneMakesRoom EpisodeAssemblerTest.FutureIncarnationsAndSeqJumpsDoNotLatch"
  "an impostor's newer incarnation of a live actor|actor key|EpisodeAssemblerTest.AnImpostorsNewerIncarnationCostsALiveActorOneEpisode"
  "a never-ending episode; batches ahead of a gap|actor key|EpisodeAssemblerTest.AnEpisodePastTheHorizonIsCut EpisodeAssemblerTest.PendingIsBoundedInBatchesAndBytes"
  "observations or goals of 1e30|actor key|EpisodeAssemblerTest.AnObservationOutOfItsBoundRefusesTheWholeEpisode"
  "steps of a never-ending episode toward the budget|actor key|RateLimiter.StepsThatWereNotStoredBuyNothing RateLimiter.TheBudgetNeverPassesTheRun"
  "the signed bad values across processes against a live udpm run|run and actor key|processes.bad_messages"
  "ROBOT_STATUS with seq or utime INT64_MAX-1|robot key|Bridge.StatusesFromTheFutureOrFarAheadInSeqDoNotLatch"
  "ROBOT_COMMAND far ahead in seq or time|robot key|Bridge.ACommandFarAheadInSeqOrTimeIsRefusedAndTheBridgeKeepsControl"
  "ROBOT_COMMAND or an e-stop release signed with the run key|run key|AuthBusTest.TheRobotChannelsTakeTheirOwnKey processes.bridge"
  "an engage from an older incarnation; an engage or release replayed|robot key, outsider|BridgeSigned.EngagesAlwaysStopAndOnlyFreshReleasesRelease"
  "an engage read more than 10 s after it was sent|robot key|AuthBusTest.AnAuthenticSubscriptionHandsOnLateAndRepeatedMessagesMarked"
  "a bridge reset after an engage; a restarted robot sim|operator|Bridge.AResetAfterAnEngageHearsTheReleaseItself Bridge.ADriverComesUpStoppedUntilAReleaseSentAfterItStarted"
  "a bridge through launch.sh, engage then release|operator|launch.overlay_planner_refusal"
  "hostile weights: full torque on every joint|run key|Bridge.HostileActionsCannotDriveAJointIntoItsLimit Bridge.TorquesBeyondLimitsAreClippedOnBothSides"
  "a start time INT64_MAX or 9 s ahead, or seq UINT64_MAX, under a real name|key holder|AuthBusTest.AFutureStartTimeOrAnImpossibleSeqUnderARealNameLatchesNothing AuthBusTest.AStartTimeJustInsideTheSkewUnderARealNameLatchesNothing"
  "a forged seq far ahead under a sender's own incarnation|key holder|AuthBusTest.AForgedSeqFarAheadSilencesTheRealSenderOnlyUntilItsNextMessage"
  "weights, control or plans signed by an actor host's key|actor key|AuthBusTest.AnActorKeyCannotSignTheLearnersMessages"
  "a role key file used as another role's, or with a flipped bit|operator, file writer|AuthRoles.RoleKeyFilesRoundTripAndAreCheckedOnRead"
  "an earlier run's stop replayed to the next run's actors|outsider|EmbeddedRun.AnEarlierRunsStopDoesNotEndTheNextRunsActor"
  "--insecure stats, prefixed channels too|-|AuthBusTest.InsecureModeMarksEveryStatsMessage"
  "checkpoint bit flips, 1e30 weights, 10^15 steps, trailer removed; NaN in Adam state|file writer|TrainerTest.CorruptedOrNonFiniteCheckpointsAreRefused"
  "replay snapshot with NaN and a valid crc, truncated or mismatched|file writer|ReplaySnapshot.CorruptedTruncatedOrMismatchedFilesAreRefusedAndChangeNothing"
  "kill -9 during checkpointing; a full disk|operator|crash_safety.kill9_and_full_disk"
  "a second actor with an id in use|operator|processes.learn"
  "oversize datagrams on TDM_WEIGHTS|outsider|AuthBusTest.OversizeDatagramsAreDroppedBeforeAuthentication"
  "random channel names a subscription hears|outsider|DropCounters.RandomChannelNamesCannotGrowTheCounters"
  "100 datagrams of 1 MB before the node reads; a flood before handling|outsider|LcmBusTest.AFloodOfBigMessagesIsBoundedInBytes LcmBusUdpm.AFloodBeforeHandlingIsHeldBounded"
  "a flood of new channel names (LCM's name cache)|outsider|LcmBusUdpm.AFloodOfChannelNamesRenewsLcmAndSubscriptionsGoOn LcmBusUdpm.HonestTrafficOnFewChannelsNeverRenews"
  "floods of 1 MB, 60 kB and random-name datagrams at a live run's nodes|outsider|flood.rss_bounded"
)
echo "| attack | who | tests | result |"
echo "| --- | --- | --- | --- |"
failed=0
for row in "${rows[@]}"; do
  IFS='|' read -r what who tests <<< "$row"
  result=pass
  for t in $tests; do
    # anchored: exactly this test; a name that matches none is a failure too (a renamed test)
    out=$(ctest --test-dir "$build" -R "^${t//./\\.}\$" --output-on-failure 2>&1)
    if ! grep -q "100% tests passed" <<< "$out"; then result="**FAIL ($t)**"; failed=1; fi
  done
  echo "| $what | $who | \`${tests// /\`, \`}\` | $result |"
done
exit $failed
