//! `/jobs/{id}/stream`: history, then live events, to every subscriber.

use cp_ppo::service::ServiceConfig;
use std::time::Duration;

use super::support::*;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_stream_sends_history_then_live_events_to_every_subscriber_and_ends_with_the_status() {
    let t = spawn(1, ServiceConfig::default()).await;
    let id = t.create(&short_job()).await;
    let ws_url = format!("ws://{}/jobs/{id}/stream", t.server.addr);
    // Two subscribers from the start, a third once some history exists.
    let first = tokio::spawn(read_stream(ws_url.clone()));
    let second = tokio::spawn(read_stream(ws_url.clone()));
    t.wait_for(id, Duration::from_secs(60), |j| {
        j["progress"]["steps_done"].as_u64() >= Some(512)
    })
    .await;
    let late = tokio::spawn(read_stream(ws_url.clone()));
    let all_steps: Vec<u64> = (1..=8).map(|k| k * 256).collect();
    for handle in [first, second, late] {
        let messages = handle.await.unwrap();
        assert_eq!(
            messages[0]["type"], "status",
            "a stream opens with the job's status"
        );
        assert_eq!(
            metric_steps(&messages),
            all_steps,
            "the whole curve, once, in order"
        );
        let last = messages.last().unwrap();
        assert_eq!(
            (last["type"].as_str(), last["status"].as_str()),
            (Some("status"), Some("succeeded"))
        );
        assert!(messages.iter().any(|m| m["type"] == "checkpoint"));
        let metric = messages.iter().find(|m| m["type"] == "metric").unwrap();
        for field in [
            "q_hat",
            "coverage_online",
            "coverage_window",
            "interval_width",
            "entropy",
            "steps_per_second",
        ] {
            assert!(metric.get(field).is_some(), "metric message lacks {field}");
        }
    }
    // After the end, a newcomer still gets the whole history and the final status.
    let after = read_stream(ws_url).await;
    assert_eq!(metric_steps(&after), all_steps);
    assert_eq!(after.last().unwrap()["status"], "succeeded");
    t.server.stop().await;
}
