"""The run's ROS domain and its isolation environment: the rule lives in `sar_common.domain`
(shared with `./sar bench sim`, which cannot import sar_bringup); this module keeps the names
the launcher, the benches and the tests use."""

from sar_common.domain import (
    DEFAULT_RANGE,
    FASTDDS_RMWS,
    LOOPBACK,
    MAX_DOMAIN,
    UDP_BUFFER_BYTES,
    DomainClaim,
    DomainError,
    claim_domain,
    domain_range,
    fastdds_profile,
    isolation_env,
    lock_dir,
    loopback_profile,
)

__all__ = ["DEFAULT_RANGE", "FASTDDS_RMWS", "LOOPBACK", "MAX_DOMAIN", "UDP_BUFFER_BYTES",
           "DomainClaim", "DomainError", "claim_domain", "domain_range", "fastdds_profile",
           "isolation_env", "lock_dir", "loopback_profile"]
