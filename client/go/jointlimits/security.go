package jointlimits

import (
	"context"
	"crypto/tls"
	"crypto/x509"
	"fmt"
	"os"
	"strings"

	"google.golang.org/grpc"
	"google.golang.org/grpc/credentials"
)

// TLSConfig says how to reach a server started with --tls-cert (and
// --tls-client-ca for mutual TLS).
type TLSConfig struct {
	// CAFile holds the CA certificates (PEM) that sign the server's
	// certificate; empty: the system's roots.
	CAFile string
	// CertFile and KeyFile are this client's certificate chain and key
	// (PEM), for mutual TLS: both or neither.
	CertFile, KeyFile string
	// ServerName is the name the server's certificate must carry, when it
	// is not the address's host.
	ServerName string
}

// WithTLS returns the dial option for TLS as cfg says, for Dial:
//
//	tlsOpt, err := jointlimits.WithTLS(jointlimits.TLSConfig{CAFile: "ca.pem"})
//	c, err := jointlimits.Dial("jointlimits.example:50051", tlsOpt,
//		jointlimits.WithToken(token))
//
// The error names the file that cannot be read or parsed.
func WithTLS(cfg TLSConfig) (grpc.DialOption, error) {
	conf := &tls.Config{MinVersion: tls.VersionTLS12, ServerName: cfg.ServerName}
	if cfg.CAFile != "" {
		pem, err := os.ReadFile(cfg.CAFile)
		if err != nil {
			return nil, fmt.Errorf("jointlimits: TLS CA: %w", err)
		}
		pool := x509.NewCertPool()
		if !pool.AppendCertsFromPEM(pem) {
			return nil, fmt.Errorf("jointlimits: TLS CA: no PEM certificate in %s", cfg.CAFile)
		}
		conf.RootCAs = pool
	}
	if (cfg.CertFile == "") != (cfg.KeyFile == "") {
		return nil, fmt.Errorf("jointlimits: TLS: CertFile and KeyFile go together")
	}
	if cfg.CertFile != "" {
		pair, err := tls.LoadX509KeyPair(cfg.CertFile, cfg.KeyFile)
		if err != nil {
			return nil, fmt.Errorf("jointlimits: TLS client certificate %s: %w", cfg.CertFile, err)
		}
		conf.Certificates = []tls.Certificate{pair}
	}
	return grpc.WithTransportCredentials(credentials.NewTLS(conf)), nil
}

// bearer is the per-call credentials of WithToken; its String hides the
// token, so that printing it (%v) shows none.
type bearer struct{ token string }

func (b bearer) GetRequestMetadata(context.Context, ...string) (map[string]string, error) {
	return map[string]string{"authorization": "Bearer " + b.token}, nil
}

// RequireTransportSecurity is false: the server's loopback plaintext takes
// tokens too. Across a network, use WithTLS as well.
func (b bearer) RequireTransportSecurity() bool { return false }

func (b bearer) String() string { return "Bearer <hidden>" }

// WithToken sends token (one of the server's --tokens) as `authorization:
// Bearer TOKEN` with every call. The token is trimmed of surrounding white
// space (as read from a file); it appears in no error.
func WithToken(token string) grpc.DialOption {
	return grpc.WithPerRPCCredentials(bearer{token: strings.TrimSpace(token)})
}

// TokenFromFile reads a token file for WithToken; the error names the file.
func TokenFromFile(path string) (string, error) {
	data, err := os.ReadFile(path)
	if err != nil {
		return "", fmt.Errorf("jointlimits: token file: %w", err)
	}
	token := strings.TrimSpace(string(data))
	if token == "" {
		return "", fmt.Errorf("jointlimits: token file %s is empty", path)
	}
	return token, nil
}

// WithRoundRobin spreads calls over every address the target resolves to
// (gRPC's round_robin policy): for a headless Service, dial
// "dns:///jointlimits.NAMESPACE.svc.cluster.local:50051".
func WithRoundRobin() grpc.DialOption {
	return grpc.WithDefaultServiceConfig(`{"loadBalancingConfig": [{"round_robin": {}}]}`)
}
