//! Which env-server addresses the service may connect to: a user registers an address, and a
//! worker connects to it, so an open list would let any API user make the workers reach any
//! host their network reaches. Loopback only unless the operator says otherwise.

use std::net::{IpAddr, SocketAddr, ToSocketAddrs};

use ipnet::IpNet;

/// The networks env servers may be on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AddressPolicy {
    allowed: Vec<IpNet>,
}

impl Default for AddressPolicy {
    /// Loopback only: 127.0.0.0/8 and ::1.
    fn default() -> Self {
        AddressPolicy {
            allowed: vec![
                "127.0.0.0/8".parse().expect("a valid network"),
                "::1/128".parse().expect("a valid network"),
            ],
        }
    }
}

impl AddressPolicy {
    /// A policy from a comma-separated list of networks (`10.0.0.0/8`), addresses
    /// (`192.168.1.20`), `loopback`, or `any`.
    pub fn parse(list: &str) -> Result<AddressPolicy, String> {
        let mut allowed = Vec::new();
        for entry in list.split(',').map(str::trim).filter(|e| !e.is_empty()) {
            match entry {
                "loopback" => allowed.extend(AddressPolicy::default().allowed),
                "any" => allowed.extend([
                    "0.0.0.0/0".parse::<IpNet>().expect("a valid network"),
                    "::/0".parse::<IpNet>().expect("a valid network"),
                ]),
                _ => allowed.push(
                    entry
                        .parse::<IpNet>()
                        .or_else(|_| entry.parse::<IpAddr>().map(IpNet::from))
                        .map_err(|_| {
                            format!(
                                "'{entry}' is not a network (10.0.0.0/8), an address, \
                                 'loopback' or 'any'"
                            )
                        })?,
                ),
            }
        }
        if allowed.is_empty() {
            return Err("the list of env hosts is empty".into());
        }
        Ok(AddressPolicy { allowed })
    }

    fn allows(&self, ip: IpAddr) -> bool {
        // An IPv4 address mapped into IPv6 is the IPv4 address.
        let ip = match ip {
            IpAddr::V6(v6) => v6.to_ipv4_mapped().map_or(ip, IpAddr::V4),
            v4 => v4,
        };
        self.allowed.iter().any(|net| net.contains(&ip))
    }

    /// Resolves `host:port` (blocking: DNS) and checks every address it resolves to; the
    /// addresses to connect to, so that a later DNS answer cannot move the env elsewhere.
    pub fn resolve(&self, address: &str) -> Result<Vec<SocketAddr>, String> {
        let resolved: Vec<SocketAddr> = address
            .to_socket_addrs()
            .map_err(|e| format!("the address '{address}' is not host:port that resolves: {e}"))?
            .collect();
        if resolved.is_empty() {
            return Err(format!("the address '{address}' resolves to nothing"));
        }
        if let Some(refused) = resolved.iter().find(|a| !self.allows(a.ip())) {
            return Err(format!(
                "the address '{address}' ({}) is not among the env hosts this service may \
                 connect to ({}); the operator allows more with --allow-env-hosts",
                refused.ip(),
                self.describe()
            ));
        }
        Ok(resolved)
    }

    fn describe(&self) -> String {
        self.allowed
            .iter()
            .map(ToString::to_string)
            .collect::<Vec<_>>()
            .join(", ")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn loopback_is_the_default_and_nothing_else_is_reached() {
        let policy = AddressPolicy::default();
        assert_eq!(policy.resolve("127.0.0.1:7000").unwrap().len(), 1);
        assert!(policy.resolve("[::1]:7000").is_ok());
        let refused = policy.resolve("10.1.2.3:7000").unwrap_err();
        assert!(refused.contains("10.1.2.3") && refused.contains("--allow-env-hosts"));
        let mapped = policy.resolve("[::ffff:10.1.2.3]:7000").unwrap_err();
        assert!(mapped.contains("--allow-env-hosts"), "{mapped}");
        let no_port = policy.resolve("no-port").unwrap_err();
        assert!(no_port.contains("is not host:port"), "{no_port}");
    }

    #[test]
    fn a_list_allows_its_networks_and_refuses_what_is_not_one() {
        let policy = AddressPolicy::parse("10.0.0.0/8, 192.168.1.20").unwrap();
        assert!(policy.resolve("10.200.0.1:1").is_ok());
        assert!(policy.resolve("192.168.1.20:1").is_ok());
        for outside in ["192.168.1.21:1", "127.0.0.1:1"] {
            let refused = policy.resolve(outside).unwrap_err();
            assert!(refused.contains("--allow-env-hosts"), "{refused}");
        }
        assert!(
            AddressPolicy::parse("any")
                .unwrap()
                .resolve("8.8.8.8:53")
                .is_ok()
        );
        assert_eq!(
            AddressPolicy::parse("example.com").unwrap_err(),
            "'example.com' is not a network (10.0.0.0/8), an address, 'loopback' or 'any'"
        );
        assert_eq!(
            AddressPolicy::parse(" , ").unwrap_err(),
            "the list of env hosts is empty"
        );
    }
}
